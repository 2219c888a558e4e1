"""refract: OpenCL refraction kernels on NumPy arrays.

Conventions (the C++ API's and the CLI's, exactly):

- ``incident`` (I) points **towards** the surface; ``normal`` (N) is a unit vector pointing
  **into medium 1** (index ``eta1``); medium 2 (index ``eta2``) is on the other side.
- A ray with I·N < 0 goes from medium 1 into medium 2, eta = eta1/eta2; a ray with I·N > 0
  leaves medium 2 (the formulas use -N and eta = eta2/eta1). eta is always incident-side index /
  transmitted-side index. T lies on the far side of the surface, R on the near side; both unit.
- ``status`` per ray (uint8): 0 refracted, 1 total internal reflection (T = 0), 2 invalid input
  (a NaN or infinite component, or a zero-length I or N: T = R = 0).

Arrays: directions are C-contiguous (n,3) rows (layout "packed"), (n,4) rows ("xyzw", w ignored,
0 in outputs) or (3,n) planes ("planar"); (3,3) and (3,4) are rows. The float tiers store float32,
the double tier float64; inputs of the tier's dtype are read in place on devices that share host
memory (PoCL on the CPU), float64 inputs under a float tier are rounded to float32 once (a copy, as
the CLI does), and lists, strided views, Fortran-order and unaligned arrays are read from a
C-contiguous, aligned copy. Outputs come back in the inputs' layout, in 64-byte aligned arrays
that Python owns, or are written into the arrays given with ``out=``. Anything else raises
ArgumentError, and nothing is written into ``out=``.
"""

from __future__ import annotations

import dataclasses
import json
import os
import threading
from typing import Any, Mapping, Sequence, Union

import numpy as np
import numpy.typing as npt

from . import _refract
from ._refract import (  # noqa: F401  (re-exported)
    ArgumentError,
    BuildError,
    Error,
    HostMemoryError,
    Material,
    OpenCLError,
    UnsupportedError,
)

__all__ = [
    "ArgumentError", "BuildError", "Engine", "Error", "HostMemoryError", "Material",
    "OpenCLError", "Scene", "UnsupportedError", "OUTPUTS", "DEFAULT_OUTPUTS", "AccuracyRow",
    "accuracy", "catalogue", "default_engine", "device_functions_source", "devices", "material",
    "trace",
]
__version__ = "0.1.0"

#: What ``scene=`` takes: a Scene, a scene document as a dict, or a scene file's path.
SceneLike = Union["Scene", Mapping[str, Any], str, "os.PathLike[str]"]
#: The incident Stokes vectors: an (n,4) array (S0..S3 per row, as ``refract trace --stokes``)
#: or four (n,) arrays (S0, S1, S2, S3).
StokesLike = Union[npt.ArrayLike, Sequence[npt.ArrayLike]]
#: A list of names or one comma-separated string ("heckbert,whitted").
Names = Union[Sequence[str], str]

#: Every output name, in the table order of include/refract/outputs.h.
OUTPUTS: tuple[str, ...] = tuple(name for name, _kind, _default in _refract.OUTPUT_TABLE)
#: What a plain trace writes (T, R and the status).
DEFAULT_OUTPUTS: tuple[str, ...] = tuple(
    name for name, _kind, default in _refract.OUTPUT_TABLE if default)


def device_functions_source() -> str:
    """The OpenCL C text of refract's device functions (every method and form, reflection,
    Fresnel; lane sets of 1, 4, 8 and 16 rays), for a kernel of your own: put it in front of your
    source (``pyopencl.Program(ctx, refract.device_functions_source() + mine)``). Every name it
    defines starts with ``refract_`` or ``REFRACT_``; ``refract_real`` is float unless your source
    defines ``REFRACT_COMPUTE_DOUBLE`` before it. Conventions as everywhere in refract: I points
    towards the surface, N is unit and points into the incident medium (against I), and the
    formulas take eta_i (the incident side's index) and eta_t (the transmitted side's), eta =
    eta_i / eta_t; each returns the TIR mask and writes the unit T, or the zero vector where the
    mask is set (docs/embedding.md)."""
    return _refract.device_functions_source()


def devices() -> list[dict[str, Any]]:
    """Every OpenCL device of every platform, as ``refract devices --json`` lists them: each the
    library's device-information record (platform_index, device_index, platform_name,
    platform_version, device_name, device_version, driver_version, types, fp64,
    correctly_rounded_divide_sqrt, host_unified_memory, max_alloc_bytes, global_memory_bytes,
    global_cache_bytes, compute_units, description; ``Engine.device`` has the same keys) plus
    ``library_default``, whether the library picks it with no selection."""
    return _refract.devices()


def _round_to_storage(a, precision: str):
    """float64 arrays under a float tier: rounded to float32 once (the CLI's conversion)."""
    if (isinstance(a, np.ndarray) and a.dtype == np.float64 and precision not in
            ("double", "float64")):
        return a.astype(np.float32)
    return a


def _as_rays(a, precision):
    """Directions as NumPy takes them in: a list or tuple becomes an array of the tier's dtype,
    and a strided view, a Fortran-order array or an array whose data is not aligned to its
    element size (as unpickled buffers can be: Dask's transfers between workers) a C-contiguous,
    aligned copy (an array already so is read in place)."""
    if isinstance(a, (list, tuple)):
        a = np.asarray(a, np.float64 if precision in ("double", "float64") else np.float32)
    return _readable_in_place(a)


def _readable_in_place(a):
    """An array the kernel can read in place (C-contiguous, aligned): itself, or such a copy."""
    if isinstance(a, np.ndarray) and not (a.flags.c_contiguous and a.flags.aligned):
        a = np.require(a, requirements=["C", "A"])
    return a


def _one_normal_for_every_ray(normal, incident):
    """One normal, (3,) or (1,3), for every ray of an (n,3) or (n,4) incident (the CLI's
    --normal x,y,z): repeated n times (a copy of n rows)."""
    if (isinstance(normal, np.ndarray) and isinstance(incident, np.ndarray)
            and normal.shape in ((3,), (1, 3)) and incident.ndim == 2
            and incident.shape[1] in (3, 4)):
        row = normal.reshape(1, 3)
        if incident.shape[1] == 4:
            row = np.concatenate([row, np.zeros((1, 1), row.dtype)], axis=1)
        return np.ascontiguousarray(np.broadcast_to(row, (incident.shape[0], incident.shape[1])))
    return normal


def _as_interface_indices(interface):
    """Per-ray interface indices of any integer dtype (np.arange gives int64) as int32, the
    type the kernels read; values outside int32 are refused, naming the first."""
    if not isinstance(interface, np.ndarray) or interface.dtype == np.int32:
        return interface
    if interface.dtype.kind not in "iu":
        raise ArgumentError(f"interface is {interface.shape} {interface.dtype}; expected "
                            "integers (int32, or any integer dtype within int32's range)")
    info = np.iinfo(np.int32)
    outside = np.flatnonzero((interface < info.min) | (interface > info.max))
    if outside.size:
        k = int(outside[0])
        raise ArgumentError(f"interface: element {k} is {interface.flat[k]}, outside int32")
    return np.ascontiguousarray(interface, np.int32)


class Scene:
    """A scene (docs/scenes.md): materials, interfaces, which side rays arrive from, their
    wavelengths and the outputs. N points into an interface's ``outside`` material (medium 1).

    ``Scene(dict)`` or ``Scene.from_file(path)``; ``scene.explain()`` says which effects the
    kernel simulates and why (``refract scene explain``)."""

    def __init__(self, description: Mapping[str, Any] | str | os.PathLike[str], *,
                 source: str | None = None) -> None:
        if isinstance(description, Mapping):
            self._s = _refract._Scene.parse_text(json.dumps(description),
                                                 source or "scene given as a dict")
        elif isinstance(description, (str, os.PathLike)):
            self._s = _refract._Scene.parse_file(os.fspath(description))
        else:
            raise ArgumentError("scene: a dict or the path of a scene file, not "
                                f"{type(description).__name__}")

    @classmethod
    def from_file(cls, path: str | os.PathLike) -> "Scene":
        return cls(path)

    @classmethod
    def _wrap(cls, s) -> "Scene":
        self = cls.__new__(cls)
        self._s = s
        return self

    def explain(self) -> dict[str, dict[str, str]]:
        """Each effect ("transmitted", ..., "tir_handling", "fresnel", "dispersion", ...) with its
        value ("on"/"off" or the model's name) and the reason, as ``refract scene explain``."""
        return self._s.explain()

    @property
    def outputs(self) -> list[str]:
        """The outputs the kernel writes (the scene's, plus status under tir: flag)."""
        return self._s.outputs

    @property
    def interfaces(self) -> list[tuple[str, str, str]]:
        """(name, outside, inside) per interface: N points into outside."""
        return self._s.interfaces

    @property
    def wavelength_nm(self) -> tuple[float, float] | None:
        return self._s.wavelength_nm

    @property
    def materials(self) -> dict[str, Material]:
        return {name: _refract._scene_material(self._s, name) for name in self._s.materials}

    @property
    def source(self) -> str:
        return self._s.source

    def __repr__(self) -> str:
        return f"refract.Scene({self.source!r}, outputs={self.outputs})"


def catalogue() -> list[Material]:
    """The built-in materials (vacuum, air, water, N-BK7, fused-silica, diamond)."""
    return _refract._catalogue()


def material(name: str) -> Material:
    """A catalogue material by name (ArgumentError listing the names otherwise)."""
    return _refract._material(name)


def _names(value, what):
    """A list of names from None (none: the defaults), one name, or a sequence of names."""
    if value is None:
        return []
    if isinstance(value, str):
        return [value]
    value = list(value)
    for v in value:
        if not isinstance(v, str):
            raise ArgumentError(f"{what}: {v!r} is not a name")
    return value


def _tuning_dict(native):
    """{source, and the fields of the tuning's JSON} from the extension's (source, JSON)."""
    source, text = native
    return {"source": source, **json.loads(text)}


class Engine:
    """An OpenCL context, an in-order queue on one device and the programs built for it (once per
    configuration, cached). Thread-safe: several Python threads may trace through one Engine at
    once; the GIL is released while a batch runs.

    ``Engine()`` takes the device that REFRACT_DEVICE_TYPE / REFRACT_PLATFORM / REFRACT_DEVICE
    name, else PoCL's CPU device. ``platform`` (an index, a substring of the platform's name or a
    vendor alias such as "pocl", "intel", "nvidia"), ``device`` (an index or a substring of the
    device's name) and ``type`` ("cpu", "gpu", "accelerator", "default", "all") select as those
    variables do; giving any of them ignores the environment."""

    def __init__(self, platform: str | int | None = None, device: str | int | None = None,
                 type: str | None = None, *, _native: Any = None) -> None:
        if _native is not None:
            self._e = _native
        else:
            self._e = _refract.Engine(None if platform is None else str(platform),
                                      None if device is None else str(device), type)
        self._cl = None  # (pyopencl context, queue) for engines built on them
        # Bytes of host-array copies made on the Python side before a trace (a dtype rounded,
        # a strided or Fortran-order array made C-contiguous, one normal repeated, ...).
        self._converted = 0
        self._converted_lock = threading.Lock()

    @classmethod
    def from_pyopencl(cls, context: Any, queue: Any) -> "Engine":
        """An Engine on a user's ``pyopencl.Context`` and ``CommandQueue`` (retained for the
        Engine's lifetime): ``enqueue_trace`` then traces ``pyopencl.array.Array`` buffers of
        that context in place."""
        if queue.context.int_ptr != context.int_ptr:
            raise ArgumentError("queue belongs to another context than `context`")
        self = cls(_native=_refract.Engine._from_cl(context.int_ptr, queue.int_ptr))
        self._cl = (context, queue)
        return self

    @property
    def device(self) -> dict[str, Any]:
        return self._e.device

    @property
    def zero_copy(self) -> bool:
        """Whether host arrays are used in place (devices that share host memory)."""
        return self._e.zero_copy

    @zero_copy.setter
    def zero_copy(self, on: bool) -> None:
        self._e.zero_copy = on

    def transfer_stats(self) -> dict[str, int]:
        """Since the Engine was made: ``bytes_uploaded`` and ``bytes_read_back``, what host-array
        traces copied to and from the device (zero-copy traces copy nothing);
        ``buffers_in_place``, host arrays the device used where they lie; ``bytes_converted``,
        the copies ``trace`` made of its inputs before the engine saw them (float64 rounded to
        float32 under a float tier, lists, strided views, Fortran-order and unaligned arrays
        made C-contiguous and aligned, one normal repeated for every ray, interface indices
        made int32, the columns of an (n,4) stokes array)."""
        stats = dict(self._e.transfer_stats())
        with self._converted_lock:
            stats["bytes_converted"] = self._converted
        return stats

    def _count_conversions(self, given, used):
        """Adds the bytes of every array in `used` that is not the caller's own (`given`)."""
        copied = 0
        for before, after in zip(given, used):
            befores = before if isinstance(before, (list, tuple)) else [before]
            for a in (after if isinstance(after, list) else [after]):
                if isinstance(a, np.ndarray) and not any(a is b for b in befores):
                    copied += a.nbytes
        if copied:
            with self._converted_lock:
                self._converted += copied

    def build_stats(self) -> dict[str, float]:
        return self._e.build_stats()

    @property
    def tuning(self) -> dict[str, Any]:
        """The tuning the automatic choices (``rays_per_item=0``) follow on this device, as
        ``refract devices`` reports it: ``source`` (the generic defaults, a database entry, the
        device's cache file, or "measured" after ``tune``), the database entry's ``name`` and
        ``results`` file, the two sizes measured and, per configuration family (method, form,
        precision, layout), the choice with the seconds it was measured at."""
        return _tuning_dict(self._e._tuning)

    def tune(self, *, methods: Names | None = None, forms: Names | None = None,
             precisions: Names | None = None, layouts: Names | None = None, rounds: int = 5,
             cache_rays: int = 2**16, memory_rays: int = 2**22) -> dict[str, Any]:
        """``refract tune`` on this Engine's device: measures the automatic choices for each
        family of ``methods`` x ``forms`` x ``precisions`` x ``layouts`` (default: heckbert, both
        forms, every tier the device runs, planar and packed) at ``cache_rays`` (in cache) and
        ``memory_rays`` (from memory), ``rounds`` interleaved rounds each, keeps a choice only
        where it beats the generic defaults, writes the device's cache file (later Engines on the
        device follow it) and returns the tuning, as ``tuning`` gives it. Takes minutes."""
        for name, value, low, high in (("rounds", rounds, 1, 1000),
                                       ("cache_rays", cache_rays, 1, 2**30),
                                       ("memory_rays", memory_rays, 1, 2**30)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not (
                    low <= int(value) <= high):
                raise ArgumentError(f"{name}={value!r}: a whole number from {low} to {high}")
        if int(memory_rays) < int(cache_rays):
            raise ArgumentError(f"memory_rays={memory_rays} is below cache_rays={cache_rays}")
        return _tuning_dict(self._e._tune(
            _names(methods, "methods"), _names(forms, "forms"), _names(precisions, "precisions"),
            _names(layouts, "layouts"), int(rounds), int(cache_rays), int(memory_rays)))

    def trace(self, incident: npt.ArrayLike, normal: npt.ArrayLike, eta1: float | None = None,
              eta2: float | None = None, *, method: str = "heckbert", form: str = "stable",
              precision: str = "float", outputs: Names | None = None,
              out: Mapping[str, np.ndarray] | None = None, scene: SceneLike | None = None,
              material1: str | float | None = None, material2: str | float | None = None,
              wavelength: npt.ArrayLike | None = None, interface: npt.ArrayLike | None = None,
              fresnel: str | None = None, path_length: npt.ArrayLike | None = None,
              stokes: StokesLike | None = None, rays_per_item: int = 0) -> dict[str, np.ndarray]:
        """Traces rays through an interface; returns {output name: array}.

        ``incident`` I points towards the surface; ``normal`` N points into medium 1 (index
        ``eta1``); ``eta2`` is the other side's index; a ray with I·N > 0 leaves medium 2
        (eta = eta2/eta1). status: 0 refracted, 1 TIR (T = 0), 2 invalid input (T = R = 0).

        One of: ``eta1``/``eta2`` (outputs T, R and the status, or ``outputs``' subset of them;
        any other output, or ``fresnel``, traces the two indices as one interface of a scene, as
        the CLI's ``--material1 1.0 --material2 1.5`` does);
        ``material1``/``material2`` (catalogue names or indices, with ``wavelength`` (n,) in nm,
        ``fresnel`` "exact" or "schlick" and any ``outputs``); or ``scene`` (a Scene, a dict or a
        file; ``interface`` (n,) int32 picks each ray's interface). ``method``: heckbert, whitted,
        other; ``form``: stable, textbook; ``precision``: float-fast, float, float-correct,
        mixed, double (float32/float64 as aliases). ``outputs``: a sequence of names, or one
        comma-separated string as ``--outputs`` takes it.

        Per-ray inputs of the scene's effects (required exactly when the scene's outputs need
        them, as SceneTracer requires them; ArgumentError otherwise):
        ``path_length`` (n,) in mm, the distance T travels in the medium it enters, for
        ``transmittance`` (Beer-Lambert); ``stokes``, the incident Stokes vector S0..S3 in the
        ray's own frame (include/refract/outputs.h), for the ``stokes_reflected_*`` and
        ``stokes_transmitted_*`` outputs: an (n,4) array as ``refract trace --stokes S.npy``
        reads it (its columns copied once into four planes), or a sequence of four (n,) arrays
        (stokes_s0..s3 of the C++ API, read in place). Scalars are float32 under the float tiers
        (float64 rounded once, as the CLI does) and float64 under ``double``.
        """
        given = (incident, normal, interface, wavelength, path_length, stokes)
        incident = _as_rays(_round_to_storage(incident, precision), precision)
        normal = _as_rays(_round_to_storage(normal, precision), precision)
        normal = _one_normal_for_every_ray(normal, incident)
        interface = _readable_in_place(_as_interface_indices(interface))
        wavelength = _readable_in_place(_round_to_storage(wavelength, precision))
        path_length = _readable_in_place(_round_to_storage(path_length, precision))
        stokes = _stokes_planes(stokes, precision)
        self._count_conversions(given, (incident, normal, interface, wavelength, path_length,
                                        stokes))
        if isinstance(outputs, str):  # "transmitted,status", as the CLI's --outputs takes it
            outputs = [name.strip() for name in outputs.split(",") if name.strip()]
        for name in outputs or ():
            if name not in OUTPUTS:
                raise ArgumentError(f"outputs: '{name}' is no output (the outputs are "
                                    f"{', '.join(OUTPUTS)})")
        # eta1/eta2 with an output beyond the geometry (a reflectance, eta, ...) or a Fresnel
        # model: the interface of those two indices as a scene, as the CLI's --material1 1.0 does.
        beyond_geometry = fresnel is not None or (
            outputs is not None and any(name not in _GEOMETRY_OUTPUTS for name in outputs))
        uses_scene = (scene is not None or material1 is not None or material2 is not None
                      or (beyond_geometry and eta1 is not None and eta2 is not None))
        if not uses_scene:
            for name, value in (("wavelength", wavelength), ("interface", interface),
                                ("fresnel", fresnel), ("path_length", path_length),
                                ("stokes", stokes)):
                if value is not None:
                    raise ArgumentError(f"{name} is for scene traces (scene= or material1/2=), "
                                        "not for eta1/eta2")
            if eta1 is None or eta2 is None:
                raise ArgumentError(
                    ("eta1" if eta1 is None else "eta2") + " is required: the index of medium "
                    + ("1, the side N points into" if eta1 is None else "2, the other side")
                    + " (or give material1=/material2= or scene=)")
            names = DEFAULT_OUTPUTS if outputs is None else tuple(outputs)
            return self._e._trace(incident, normal, float(eta1), float(eta2), method, form,
                                  precision, list(names), out, rays_per_item)
        s = self._scene_for(scene, material1, material2, eta1, eta2, wavelength, outputs,
                            fresnel)
        per_ray = {"wavelength": wavelength, "interface_index": interface,
                   "path_length": path_length}
        for c, plane in enumerate(stokes or ()):
            per_ray[f"stokes_s{c}"] = plane
        try:
            return self._e._trace_scene(s._s, incident, normal, per_ray, method, form,
                                        precision, out, rays_per_item)
        except ArgumentError as e:
            # SceneTracer names its C++ inputs; say which argument of this call that is.
            text = str(e)
            argument = _ARGUMENT_OF_INPUT.get(text.split(" ", 1)[0])
            if argument and (" is missing: " in text or " was given but " in text):
                raise ArgumentError(f"{text} (refract.trace's {argument}=)") from None
            raise

    def accuracy(self, *, methods: Names | None = None, forms: Names | None = None,
                 precisions: Names | None = None, families: Names | None = None,
                 rays_per_batch: int = 256, seed: int = 20261213) -> list["AccuracyRow"]:
        """``refract.accuracy`` on this Engine's device."""
        # The real ranges, as the CLI's --rays-per-batch and --seed give them.
        for name, value, low, high, shown in (
                ("rays_per_batch", rays_per_batch, 1, 2**24, "from 1 to 16777216 (2^24)"),
                ("seed", seed, 0, 2**64 - 1, "from 0 to 2^64-1")):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not (
                    low <= int(value) <= high):
                raise ArgumentError(f"{name}={value!r}: a whole number {shown}")
        rows = self._e._accuracy(_names(methods, "methods"), _names(forms, "forms"),
                                 _names(precisions, "precisions"), _names(families, "families"),
                                 int(rays_per_batch), int(seed))
        return [AccuracyRow(**row) for row in rows]

    @staticmethod
    def _scene_for(scene, material1, material2, eta1, eta2, wavelength, outputs, fresnel):
        if scene is not None:
            for name, value in (("material1", material1), ("material2", material2),
                                ("eta1", eta1), ("eta2", eta2)):
                if value is not None:
                    raise ArgumentError(f"{name} cannot be given with scene= (the scene names "
                                        "its materials)")
            if outputs is None and fresnel is None:
                return scene if isinstance(scene, Scene) else Scene(scene)
            # The scene with these outputs or this Fresnel model in place of its own: the
            # document is changed and read again, so the same checks apply.
            if isinstance(scene, Scene):
                raise ArgumentError("outputs=/fresnel= with a Scene object: give the scene as a "
                                    "dict or a file to override them")
            if isinstance(scene, Mapping):
                doc, source = dict(scene), "scene given as a dict"
            else:
                with open(scene, encoding="utf-8") as f:
                    doc, source = json.load(f), os.fspath(scene)
            if outputs is not None:
                doc["outputs"] = list(outputs)
            if fresnel is not None:
                doc["fresnel"] = fresnel
            return Scene(doc, source=source)
        for name, material_, eta in (("1", material1, eta1), ("2", material2, eta2)):
            if material_ is not None and eta is not None:
                raise ArgumentError(f"material{name} and eta{name} both given; give one")
        m1 = material1 if material1 is not None else eta1
        m2 = material2 if material2 is not None else eta2
        if m1 is None or m2 is None:
            raise ArgumentError("material" + ("1" if m1 is None else "2") + " (or eta"
                                + ("1" if m1 is None else "2") + ") is required")
        w_range = None
        if wavelength is not None:
            w = np.asarray(wavelength)
            finite = w[np.isfinite(w)] if w.size else w
            if finite.size:
                w_range = (float(finite.min()), float(finite.max()))
        names = list(DEFAULT_OUTPUTS if outputs is None else outputs)
        return Scene._wrap(_refract._Scene.interface(m1, m2, w_range, names, fresnel))

    def enqueue_trace(self, incident: Any, normal: Any, eta1: float, eta2: float, *,
                      out: Mapping[str, Any] | None = None, outputs: Sequence[str] | None = None,
                      method: str = "heckbert", form: str = "stable",
                      precision: str | None = None, wait_for: Sequence[Any] | None = None,
                      queue: Any = None, rays_per_item: int = 0) -> tuple[dict[str, Any], Any]:
        """Enqueues a trace of ``pyopencl.array.Array`` rays (of this Engine's context) in place:
        (n,3), (n,4) or (3,n) arrays of the tier's dtype, as for ``trace``: float64 for
        ``precision="double"`` (alias float64), float32 for the other tiers. Without
        ``precision`` the arrays' dtype picks it: float64 arrays the double tier, float32 ones
        the float tier. Arrays of another dtype than the tier's are refused (ArgumentError): a
        device array is read in place, never converted. Waits for the ``wait_for`` events,
        blocks nothing, and returns ``(outputs, event)``: a dict of pyopencl arrays (``out``'s
        where given, else new ones on ``queue``) and the kernel's ``pyopencl.Event``. I towards
        the surface, N into medium 1 (eta1); eta = incident-side / transmitted-side index."""
        import pyopencl as cl
        import pyopencl.array as cla

        if self._cl is None:
            raise ArgumentError("enqueue_trace needs an Engine made with "
                                "Engine.from_pyopencl(context, queue)")
        context, own_queue = self._cl
        queue = queue or own_queue
        arrays = {"incident": incident, "normal": normal}
        for name, a in arrays.items():
            if not isinstance(a, cla.Array):
                raise ArgumentError(f"{name} is a {type(a).__name__}, not a pyopencl.array.Array")
        layout, count = _device_layout(incident, "incident")
        if _device_layout(normal, "normal") != (layout, count):
            raise ArgumentError(f"incident is {incident.shape} {incident.dtype} but normal is "
                                f"{normal.shape} {normal.dtype}: give both in one layout and "
                                "count")
        if precision is None:
            if incident.dtype == np.float64:
                precision = "double"
            elif incident.dtype == np.float32:
                precision = "float"
            else:
                raise ArgumentError(f"incident is {incident.shape} {incident.dtype}: rays are "
                                    "float32 (the float tiers) or float64 (precision 'double')")
        dtype = np.float64 if precision in ("double", "float64") else np.float32
        for name, a in arrays.items():
            if a.dtype != dtype:
                raise ArgumentError(
                    f"{name} is {a.shape} {a.dtype} but precision '{precision}' reads "
                    f"{np.dtype(dtype)} rays in place (a device array is never converted): give "
                    f"{np.dtype(dtype)} arrays, or the precision of {a.dtype} arrays "
                    "('double' for float64, a float tier for float32; left out, the arrays' "
                    "dtype picks it)")
        names = DEFAULT_OUTPUTS if outputs is None else tuple(outputs)
        out = dict(out or {})
        for name in out:
            if name not in names:
                raise ArgumentError(f"out['{name}'] is given but '{name}' is not among the "
                                    "outputs traced")
        kinds = {name: kind for name, kind, _ in _refract.OUTPUT_TABLE}
        for name in names:
            if name not in kinds:
                raise ArgumentError(f"outputs: '{name}' is no output (the outputs are "
                                    f"{', '.join(OUTPUTS)})")
            shape = incident.shape if kinds[name] == "vector" else (count,)
            want = np.uint8 if kinds[name] == "byte" else dtype
            if name not in out:
                out[name] = cla.empty(queue, shape, want)
            elif out[name].shape != shape or out[name].dtype != want:
                raise ArgumentError(f"out['{name}'] is {out[name].shape} {out[name].dtype}; "
                                    f"expected {shape} {np.dtype(want)}")
        buffers = {}
        for name, a in list(arrays.items()) + list(out.items()):
            if not a.flags.c_contiguous:
                raise ArgumentError(f"{name} is not C-contiguous")
            if a.context.int_ptr != context.int_ptr:
                raise ArgumentError(f"{name} is a buffer of another OpenCL context")
            per_ray = a.dtype.itemsize * (a.shape[1] if (a.ndim == 2 and layout != "planar")
                                          else 1)
            if a.offset % per_ray:
                raise ArgumentError(f"{name}'s offset ({a.offset} bytes) is not a whole ray")
            buffers[name] = (a.base_data.int_ptr, a.offset // per_ray)
        events = [e.int_ptr for e in (wait_for or [])]
        event = self._e._enqueue_device(layout, count, count if layout == "planar" else 0,
                                        buffers, float(eta1), float(eta2), method, form,
                                        precision, events, queue.int_ptr, rays_per_item)
        return out, cl.Event.from_int_ptr(event, retain=False)


#: The outputs of a plain trace (eta1/eta2): the geometry alone; any other output makes the
#: two indices a scene's interface.
_GEOMETRY_OUTPUTS = ("transmitted", "reflected", "status")

#: SceneTracer's per-ray inputs and the arguments of Engine.trace that carry them.
_ARGUMENT_OF_INPUT = {"wavelength_nm": "wavelength", "interface_index": "interface",
                      "path_length": "path_length", "stokes_s0": "stokes", "stokes_s1": "stokes",
                      "stokes_s2": "stokes", "stokes_s3": "stokes"}


def _stokes_planes(stokes, precision):
    """The incident Stokes vectors as four (n,) arrays: an (n,4) array's columns (copied, as the
    CLI's --stokes S.npy is), or the four arrays given (read in place)."""
    if stokes is None:
        return None
    if isinstance(stokes, np.ndarray):
        if stokes.ndim != 2 or stokes.shape[1] != 4:
            raise ArgumentError(f"stokes is {stokes.shape} {stokes.dtype}; expected (n,4) rows "
                                "S0..S3 (or a sequence of four (n,) arrays)")
        if stokes.dtype.kind != "f":
            raise ArgumentError(f"stokes is {stokes.shape} {stokes.dtype}; expected float32 or "
                                "float64")
        return [_round_to_storage(np.ascontiguousarray(stokes[:, c]), precision)
                for c in range(4)]
    if isinstance(stokes, (list, tuple)) and len(stokes) == 4:
        return [_readable_in_place(_round_to_storage(plane, precision)) for plane in stokes]
    raise ArgumentError(f"stokes is a {type(stokes).__name__}; expected an (n,4) array or a "
                        "sequence of four (n,) arrays (S0..S3)")


def _device_layout(a, name):
    if a.ndim == 2 and a.shape[1] in (3, 4):
        return ("packed" if a.shape[1] == 3 else "xyzw"), a.shape[0]
    if a.ndim == 2 and a.shape[0] == 3:
        return "planar", a.shape[1]
    raise ArgumentError(f"{name} is {a.shape} {a.dtype}: directions are (n,3), (n,4) or (3,n)")


_default: Engine | None = None
_default_lock = threading.Lock()


def default_engine() -> Engine:
    """The Engine refract.trace uses: made on first use (the environment's device), then kept."""
    global _default
    with _default_lock:
        if _default is None:
            _default = Engine()
        return _default


def trace(incident: npt.ArrayLike, normal: npt.ArrayLike, eta1: float | None = None,
          eta2: float | None = None, *, method: str = "heckbert", form: str = "stable",
          precision: str = "float", outputs: Names | None = None,
          out: Mapping[str, np.ndarray] | None = None, scene: SceneLike | None = None,
          material1: str | float | None = None, material2: str | float | None = None,
          wavelength: npt.ArrayLike | None = None, interface: npt.ArrayLike | None = None,
          fresnel: str | None = None, path_length: npt.ArrayLike | None = None,
          stokes: StokesLike | None = None, rays_per_item: int = 0,
          engine: Engine | None = None) -> dict[str, np.ndarray]:
    """``Engine.trace`` on ``engine`` (default: ``default_engine()``), every keyword as there.
    I (``incident``) points towards the surface, N (``normal``) into medium 1 (index ``eta1``);
    a ray with I·N > 0 leaves medium 2; eta = incident-side / transmitted-side index; status 0
    refracted, 1 TIR, 2 invalid input. ``Engine.trace`` documents each keyword."""
    return (engine or default_engine()).trace(
        incident, normal, eta1, eta2, method=method, form=form, precision=precision,
        outputs=outputs, out=out, scene=scene, material1=material1, material2=material2,
        wavelength=wavelength, interface=interface, fresnel=fresnel, path_length=path_length,
        stokes=stokes, rays_per_item=rays_per_item)


@dataclasses.dataclass(frozen=True)
class AccuracyRow:
    """One row of the accuracy report: a variant (method, form, precision) on one hard-case
    family, against the exact refraction of the rounded inputs. The fields are the keys of
    ``refract accuracy --json``'s rows, with the same values (an infinite or NaN figure, which
    the JSON writes as null, is a float here). Angle errors are in units of the storage's
    epsilon (2^-24 float, 2^-53 double); ``max_kappa_normalised_error`` = max angle error /
    (eps (1 + kappa)), held to ``bound_kappa_normalised`` by the stable forms; TIR
    misclassifications count rays outside the band |cos^2 theta_t| <= 64 eps. ``supported``
    False: the device cannot run the tier and ``note`` says why."""

    method: str
    form: str
    precision: str
    family: str
    supported: bool
    epsilon: float
    rays: int
    refracted: int
    max_angle_error_eps: float
    mean_angle_error_eps: float
    max_snell_residual_eps: float
    max_kappa_normalised_error: float
    max_unit_error_eps: float
    nan_count: int
    tir_misclassified: int
    tir_band_rays: int
    invalid_mismatches: int
    side_errors: int
    bound_kappa_normalised: float
    note: str = ""

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def accuracy(*, methods: Names | None = None, forms: Names | None = None,
             precisions: Names | None = None, families: Names | None = None,
             rays_per_batch: int = 256, seed: int = 20261213,
             engine: Engine | None = None) -> list[AccuracyRow]:
    """The accuracy report, as ``refract accuracy``: every method x form x precision tier (or
    those ``methods``, ``forms``, ``precisions`` name) over every hard-case family (or
    ``families``, "standard" among them), ``rays_per_batch`` rays in each batch of a family, the
    generators seeded with ``seed`` (the CLI's defaults: 256 and 20261213). Each variant's T is
    compared with the exact refraction (MPFR) of the same rounded I, N and indices; the same
    conventions as ``trace`` (I towards the surface, N into medium 1, eta = incident-side /
    transmitted-side index). Returns one AccuracyRow per variant and family, in the CLI's
    order; the same seed gives the CLI's figures. Runs on ``engine`` (default:
    ``default_engine()``)."""
    return (engine or default_engine()).accuracy(
        methods=methods, forms=forms, precisions=precisions, families=families,
        rays_per_batch=rays_per_batch, seed=seed)


from . import dask  # noqa: E402,F401  (refract.dask imports Dask itself only when used)
