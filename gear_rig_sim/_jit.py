"""The one place that owns the numba flags of every kernel.

``nopython`` (no Python objects in the loops), ``nogil`` (the live rig's callbacks keep running
while a kernel advances), ``cache=True`` (a second process starts warm) and no ``fastmath``:
the angle bookkeeping relies on compensated (Kahan) sums that reassociation would destroy.
Set ``NUMBA_DISABLE_JIT=1`` to run the kernels as plain Python (slow; for coverage and debugging).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import numba

F = TypeVar("F", bound=Callable[..., Any])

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
