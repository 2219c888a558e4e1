from typing import Any, Sequence

from . import Engine

engines_made: int

def worker_engine() -> Engine: ...
def trace(incident: Any, normal: Any, eta1: float | None = ..., eta2: float | None = ..., *,
          outputs: Sequence[str] | None = ..., wavelength: Any = ..., interface: Any = ...,
          path_length: Any = ..., stokes: Any = ...,
          **options: Any) -> dict[str, Any]: ...
