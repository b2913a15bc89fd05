"""The one place that owns the numba flags of every kernel.

``nopython`` (no Python objects in the loops), ``nogil`` (the live rig's callbacks keep running
while a kernel advances), ``cache=True`` (a second process starts warm) and no ``fastmath``:
the angle bookkeeping relies on compensated (Kahan) sums that reassociation would destroy.
Set ``NUMBA_DISABLE_JIT=1`` to run the kernels as plain Python (slow; for coverage and debugging).

numba keys its on-disk cache on the file of the decorated function only, so an edit to an
inlined helper in another module (mesh.py, geometry.py, faults.py …) would leave a stale
kernel in the cache. Unless ``NUMBA_CACHE_DIR`` is set, the cache therefore lives in a folder
named after a digest of the model's sources (``model/``, all that the kernels inline; under
``$XDG_CACHE_HOME`` or ``~/.cache``): any change of those sources compiles afresh, once.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import numba

F = TypeVar("F", bound=Callable[..., Any])

def _source_digest() -> str:
    digest = hashlib.sha256(numba.__version__.encode())
    for path in sorted(Path(__file__).parent.rglob("*.py")):
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _use_source_keyed_cache() -> None:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    folder = base / "gear_rig_sim" / f"numba-{_source_digest()}"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return  # numba's own default (beside the sources) still works
    numba.config.CACHE_DIR = str(folder)  # type: ignore[attr-defined]  # set at import from the environment


_use_source_keyed_cache()


def kernels_cached() -> bool:
    """Whether numba's cache holds compiled kernels for these sources (else the first call
    compiles them: tens of seconds)."""
    cache = str(getattr(numba.config, "CACHE_DIR", "") or "")
    return bool(cache) and any(Path(cache).rglob("dynamics.advance-*.nbi"))

JIT_OPTIONS: dict[str, Any] = {"nopython": True, "nogil": True, "cache": True, "error_model": "numpy"}


def kernel(function: F) -> F:
    """Compile ``function`` with the project's numba flags."""
    return numba.jit(**JIT_OPTIONS)(function)  # type: ignore[no-any-return]


def inline_kernel(function: F) -> F:
    """Like :func:`kernel`, for small helpers that numba inlines into their callers.

    Inlining at numba's level keeps the values of the hot loop in registers (a call between
    separately compiled functions passes tuples and arrays through memory).
    """
    return numba.jit(inline="always", **JIT_OPTIONS)(function)  # type: ignore[no-any-return]
