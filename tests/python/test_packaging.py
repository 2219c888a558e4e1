"""The package as pip installs it from a clone (scripts/setup.sh: plain `pip install ./python`,
with build isolation): pinned build requirements, and a wheel that carries the extension, the
type stubs and the py.typed marker."""

import importlib.metadata
import pathlib
import tomllib

import pytest

import refract
from conftest import ROOT


def test_build_requirements_are_pinned():
    project = tomllib.loads((ROOT / "python" / "pyproject.toml").read_text())
    requires = project["build-system"]["requires"]
    assert sorted(r.split("==")[0] for r in requires) == ["pybind11", "scikit-build-core"]
    assert all("==" in r for r in requires), requires
    assert project["build-system"]["build-backend"] == "scikit_build_core.build"


def test_installed_wheel_carries_extension_and_stubs():
    try:
        dist = importlib.metadata.distribution("refract")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("refract is imported from a build tree (ctest), not installed by pip")
    if not pathlib.Path(refract.__file__).is_relative_to(dist.locate_file("")):
        pytest.skip(f"refract is imported from {refract.__file__}, not the installed copy")
    files = {str(f) for f in dist.files}
    assert {"refract/__init__.py", "refract/__init__.pyi", "refract/dask.py",
            "refract/dask.pyi", "refract/py.typed"} <= files
    assert any(f.startswith("refract/_refract.") and f.endswith(".so") for f in files)
    assert dist.version == refract.__version__
