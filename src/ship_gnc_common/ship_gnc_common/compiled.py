"""numba for the direct simulator's hot loops, where it is installed. No ROS.

The plant's RK4 (:mod:`ship_plant.fused_rk4`) and the corridor's cut loop
(:mod:`ship_guidance.corridor_cuts`) are written in numba's subset of Python and compiled
the same way: no fast-math (IEEE operations in the written order, so the same bits as the
Python they are tested against) and cached on disk beside their source (a process loads
them in ~0.3 s instead of compiling). Without numba the callers run their Python loops.
"""

from __future__ import annotations

from collections.abc import Callable


def compiled_or_none(function: Callable) -> Callable | None:
    """``function`` compiled by numba (exact IEEE arithmetic, cached on disk), or None without numba."""
    try:
        from numba import njit
    except ImportError:
        return None
    return njit(cache=True, fastmath=False)(function)
