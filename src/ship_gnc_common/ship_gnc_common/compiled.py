"""numba for the direct simulator's hot loops, where it is installed. No ROS.

The equations of motion and their RK4 (:mod:`ship_gnc_model.dynamics`) and the corridor's
cut loop (:mod:`ship_guidance.corridor_cuts`) are written once, in numba's subset of Python,
and run two ways from that one source: called from Python they are plain Python functions;
:func:`compiled_or_none` compiles the same function with numba.  A helper such a function
calls is marked :func:`jitable` (numba's ``register_jitable``: the function itself for Python,
and compiled into any numba function that calls it).  No fast-math (IEEE operations in the
written order, so the compiled path gives the same bits as the Python path, tested); cached
on disk beside their source (a process loads them in ~0.3 s instead of compiling).  Without
numba the callers run the Python functions.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable


def compiled_or_none(function: Callable) -> Callable | None:
    """``function`` compiled by numba (exact IEEE arithmetic, cached on disk), or None without numba."""
    try:
        from numba import njit
    except ImportError:
        return None
    return njit(cache=True, fastmath=False)(function)


def jitable(function: Callable) -> Callable:
    """``function`` itself, registered with numba (where installed) so that a compiled caller
    compiles it in, inlined (no fast-math, as :func:`compiled_or_none`).

    Inlined in numba's IR: called as separate functions, the RK4's four right-hand sides
    (44 constants and 21 arguments each) took twice as long (46 against 23 us for 100
    sub-steps).  numba's inliner trips its own pedantic SSA check ("variable ... is not in
    scope", a ``NumbaIRAssumptionWarning`` that numba calls an internal check); the compiled
    result is tested bit for bit against the Python function, so that warning is silenced."""
    try:
        from numba.core.errors import NumbaIRAssumptionWarning
        from numba.extending import register_jitable
    except ImportError:
        return function
    warnings.filterwarnings("ignore", category=NumbaIRAssumptionWarning)
    return register_jitable(fastmath=False, inline="always")(function)
