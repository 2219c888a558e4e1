"""refract.dask: a batch held as Dask arrays, traced chunk by chunk on a Dask cluster.

``refract.dask.trace(incident, normal, eta1, eta2, ...)`` takes (n,3) or (n,4) Dask arrays
(chunked along the rays only) and returns a dict of lazy Dask arrays by output name, chunked as
the inputs. Each worker process makes one Engine on first use (its environment's device: set
REFRACT_PLATFORM / REFRACT_DEVICE there) and reuses it for every chunk it traces; the conventions
are refract.trace's: I towards the surface, N into medium 1 (index eta1), status 0 refracted, 1
TIR, 2 invalid input.
"""

from __future__ import annotations

import threading
from typing import Any, Mapping, Sequence

import numpy as np

import refract

_engine = None
_engine_lock = threading.Lock()
#: How many Engines this process has made (1 after the first chunk; tests read it).
engines_made = 0


def worker_engine() -> "refract.Engine":
    """The Engine of this process, made once and reused by every task that runs here."""
    global _engine, engines_made
    with _engine_lock:
        if _engine is None:
            _engine = refract.Engine()
            engines_made += 1
        return _engine


def _trace_block(incident, normal, *scalars, eta1, eta2, record, options, scalar_names):
    """One block: traced on this worker's Engine, the outputs side by side in one record array
    (so that every output of a block comes from one trace)."""
    extra = {name: np.ascontiguousarray(a).reshape(-1) for name, a in zip(scalar_names, scalars)}
    stokes = [extra.pop(f"stokes_s{c}") for c in range(4) if f"stokes_s{c}" in extra]
    if stokes:
        extra["stokes"] = stokes
    result = worker_engine().trace(np.ascontiguousarray(incident), np.ascontiguousarray(normal),
                                   eta1, eta2, **extra, **options)
    block = np.empty(incident.shape[0], record)
    for name in record.names:
        block[name] = result[name]
    return block


def _field(block, name):
    return np.ascontiguousarray(block[name])


def _output_kinds():
    import refract._refract as native
    return {name: kind for name, kind, _ in native.OUTPUT_TABLE}


def trace(incident: Any, normal: Any, eta1: float | None = None, eta2: float | None = None, *,
          method: str = "heckbert", form: str = "stable", precision: str = "float",
          outputs: Sequence[str] | str | None = None, scene: Mapping[str, Any] | str | None = None,
          material1: str | float | None = None, material2: str | float | None = None,
          wavelength: Any = None, interface: Any = None, fresnel: str | None = None,
          path_length: Any = None, stokes: Any = None, rays_per_item: int = 0) -> dict[str, Any]:
    """Lazy ``refract.trace`` over Dask arrays: {output name: dask.array.Array}. ``incident``
    and ``normal`` are (n,3) or (n,4) Dask (or NumPy) arrays chunked along the rays (one normal,
    (3,) or (1,3), serves every ray); ``wavelength``/``interface``/``path_length`` (n,) and
    ``stokes`` (n,4) chunked alike. The keywords are ``refract.trace``'s, with the same
    conventions (I towards the surface, N into medium 1 of index ``eta1``, eta =
    incident-side / transmitted-side index), except that ``scene`` is a dict or a file path (it
    travels to the workers). Each output is its own graph over the same blocks; compute them
    together (``dask.compute(*r.values())``) so that every block is traced once."""
    import dask.array as da

    options = {"method": method, "form": form, "precision": precision,
               "rays_per_item": rays_per_item}
    for name, value in (("scene", scene), ("material1", material1), ("material2", material2),
                        ("fresnel", fresnel)):
        if value is not None:
            options[name] = value
    incident = da.asarray(incident)
    normal = da.asarray(normal)
    if incident.ndim != 2 or incident.shape[1] not in (3, 4):
        raise refract.ArgumentError(f"incident is {incident.shape}: refract.dask traces (n,3) "
                                    "or (n,4) rows, chunked along the rays")
    if normal.shape in ((3,), (1, 3)) and incident.shape[1] == 3:
        # One normal for every ray (the CLI's --normal x,y,z), repeated lazily per chunk.
        normal = da.broadcast_to(normal.reshape(1, 3), incident.shape,
                                 chunks=(incident.chunks[0], (3,)))
    if normal.shape != incident.shape:
        raise refract.ArgumentError(f"normal is {normal.shape} but incident {incident.shape}")
    incident = incident.rechunk({1: -1})
    normal = normal.rechunk(incident.chunks)
    scalar_names, scalars = [], []
    per_ray = [("wavelength", wavelength), ("interface", interface), ("path_length", path_length)]
    if stokes is not None:
        stokes = da.asarray(stokes)
        if stokes.ndim != 2 or stokes.shape[1] != 4:
            raise refract.ArgumentError(f"stokes is {stokes.shape}; expected (n,4) rows S0..S3")
        per_ray += [(f"stokes_s{c}", stokes[:, c]) for c in range(4)]
    for name, a in per_ray:
        if a is not None:
            a = da.asarray(a)
            if a.shape != incident.shape[:1]:
                raise refract.ArgumentError(f"{name} is {a.shape}; expected "
                                            f"({incident.shape[0]},)")
            scalar_names.append(name)
            scalars.append(a.rechunk((incident.chunks[0],)))
    if "scene" in options and isinstance(options["scene"], refract.Scene):
        raise refract.ArgumentError("refract.dask: give the scene as a dict or a file path (it "
                                    "travels to the workers)")
    real = np.float64 if precision in ("double", "float64") else np.float32
    if outputs is None:
        if "scene" in options:
            names = refract.Scene(options["scene"]).outputs
        else:
            names = list(refract.DEFAULT_OUTPUTS)
    else:
        # A sequence of names, or one comma-separated string as the CLI's --outputs takes it.
        names = ([n.strip() for n in outputs.split(",") if n.strip()] if isinstance(outputs, str)
                 else list(outputs))
        options["outputs"] = names
    kinds = _output_kinds()
    fields = []
    for name in names:
        if name not in kinds:
            raise refract.ArgumentError(f"outputs: '{name}' is no output (the outputs are "
                                        f"{', '.join(refract.OUTPUTS)})")
        dtype = np.uint8 if kinds[name] == "byte" else real
        fields.append((name, dtype, (incident.shape[1],)) if kinds[name] == "vector" else
                      (name, dtype))
    record = np.dtype(fields)
    traced = da.map_blocks(_trace_block, incident, normal, *[s[:, None] for s in scalars],
                           eta1=eta1, eta2=eta2, record=record, options=options,
                           scalar_names=scalar_names, chunks=(incident.chunks[0],), drop_axis=1,
                           dtype=record, meta=np.empty((0,), record))
    result = {}
    for name in names:
        field = record.fields[name][0]
        if field.shape:
            result[name] = traced.map_blocks(_field, name, dtype=field.base,
                                             chunks=incident.chunks, new_axis=1,
                                             meta=np.empty((0, 0), field.base))
        else:
            result[name] = traced.map_blocks(_field, name, dtype=field,
                                             meta=np.empty((0,), field))
    return result
