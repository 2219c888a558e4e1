"""Engine.tuning and Engine.tune: the per-device tuning of the automatic choices, as `refract
devices` and `refract tune` give it (include/refract/tuning.hpp)."""

import json
import os
import subprocess

import numpy as np
import pytest

import refract
from conftest import CLI, random_rays


def test_tuning_is_what_refract_devices_reports(tmp_path, monkeypatch):
    monkeypatch.setenv("REFRACT_CACHE_DIR", str(tmp_path))  # no cache file: database or generic
    t = refract.Engine().tuning
    devices = json.loads(subprocess.run([str(CLI), "devices", "--json"], check=True,
                                        capture_output=True, text=True,
                                        env=dict(os.environ)).stdout)["devices"]
    selected = [d for d in devices if d["selected"]]
    assert t["source"] == selected[0]["tuning"]
    for c in t["choices"]:
        assert c["method"] in ("heckbert", "whitted", "other"), c
        assert c["form"] in ("stable", "textbook") and c["rays_per_item"] in (1, 4, 8, 16), c


def test_tune_writes_the_cache_file_a_new_engine_follows(tmp_path, monkeypatch):
    monkeypatch.setenv("REFRACT_CACHE_DIR", str(tmp_path))
    e = refract.Engine()
    t = e.tune(methods="heckbert", forms=["stable"], precisions="float", layouts="planar",
               rounds=1, cache_rays=1 << 10, memory_rays=1 << 12)
    files = list(tmp_path.glob("tuning-*.json"))
    assert len(files) == 1, "the cache file"
    assert t["source"] == f"measured (cache {files[0]})", t["source"]
    assert t["sizes"] == [1 << 10, 1 << 12]
    family = [c for c in t["choices"] if (c["method"], c["form"], c["precision"], c["layout"]) ==
              ("heckbert", "stable", "float", "planar")]
    assert len(family) == 1 and all(s > 0 for s in family[0]["tuned_seconds"])
    again = refract.Engine().tuning
    assert again["source"] == f"cache {files[0]}" and again["choices"] == t["choices"]
    # The automatic choices follow it and change no result: every output bit for bit.
    i, n = random_rays(5000)
    a = e.trace(i, n, 1.0, 1.5)
    for rays_per_item in (1, 4, 16):
        b = e.trace(i, n, 1.0, 1.5, rays_per_item=rays_per_item)
        for name in a:
            np.testing.assert_array_equal(a[name], b[name], err_msg=name)


@pytest.mark.parametrize("options, message", [
    ({"rounds": 0}, "rounds=0"),
    ({"cache_rays": 4096, "memory_rays": 1024}, "memory_rays=1024 is below cache_rays=4096"),
    ({"layouts": ["planar", "diagonal"]}, "layouts: 'diagonal' is no layout"),
    ({"methods": "snell"}, "method='snell'"),
    ({"precisions": [1]}, "precisions: 1 is not a name"),
])
def test_tune_refuses_bad_options_naming_them(options, message):
    with pytest.raises(refract.ArgumentError, match=message):
        refract.Engine().tune(**options)
