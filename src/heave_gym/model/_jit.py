"""Compiler flags shared by the physics kernels.

LLVM may contract multiply-adds, reassociate sums and use reciprocal approximations, which
speeds up the hot loop; the flags that assume no NaN or infinity are left out, so the kernel's
non-finite-state check still works.
"""

from __future__ import annotations

from numba import njit

FASTMATH = {"contract", "arcp", "nsz", "reassoc"}

# Hot-loop functions that allocate nothing are compiled without numba's reference counting
# (``_nrt=False``): its atomic increment and decrement of every array argument at each call
# took about 40 % of a control step (perf, `benchmarks/kernel_ab.py speed`).
NO_REFCOUNT = {"_nrt": False}

# Division by zero gives inf or NaN, as IEEE arithmetic does, instead of numba's default
# ZeroDivisionError: a blown-up state (a zero pivot of the mass matrix) then reaches the
# kernel's non-finite-state check and its NonFiniteStateError, which names the cause.
IEEE_DIVISION = {"error_model": "numpy"}

# States that decay towards zero (a spool at rest, a rate filter on a still joint) pass through
# subnormal numbers, on which every operation costs ~100 cycles: a holding crane's control step
# took 1.4x as long. No state or signal of the model is physical below this magnitude (SI
# units), so the kernels set such values to zero.
TINY = 1e-150


@njit(cache=True, inline="always")
def flush_tiny(value: float) -> float:
    """``value``, or 0 when its magnitude is below :data:`TINY` (keeps the kernels off
    subnormal arithmetic)."""
    return 0.0 if abs(value) < TINY else value
