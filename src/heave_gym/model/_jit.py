"""Compiler flags shared by the physics kernels.

The kernels compile with IEEE arithmetic (no fast-math flags). numba links a compiled function
into every caller's module, and LLVM optimises each copy in its context: with fast-math
(contracted multiply-adds, reassociated sums, reciprocal approximations) two copies of the same
kernel, or one compiled afresh and one loaded from numba's cache, rounded a last bit
differently. A run resumed from cached cells then differed from an uninterrupted one, and the
env's fused step from the batch's checked step (tests/test_benchmark.py, tests/test_step_path.py).
IEEE arithmetic gives the same bits in every context, for about 5 % of a hydraulic step
(docs/speed.md).
"""

from __future__ import annotations

from numba import njit

FASTMATH: set[str] = set()  # no fast-math flag: see the module docstring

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
