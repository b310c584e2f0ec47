"""What a sweep's pool worker has loaded before its first case (the fork server imports this).

The fork server imports it once and every worker forks from it with the direct simulator
imported (numpy, scipy, shapely, the blocks) and numba's compiled plant RK4 and corridor cut
loop loaded from its on-disk cache, instead of each worker paying for them on its first case
(~0.6 s for the imports, ~0.3 s a kernel).
"""

from __future__ import annotations

import numpy as np

import ship_gnc_sim.direct  # noqa: F401 - imported for the workers that fork from here
from ship_gnc_model.dynamics import warm_compiled_rk4
from ship_guidance.corridor import INSIDE_TOLERANCE_M
from ship_guidance.corridor_cuts import compiled_cut_kernel


def warm_compiled_plant() -> bool:
    """Load the compiled RK4 for the argument types the plant passes (one zero step);
    False without numba or when it fails here (the fork server must not die of it: the
    workers then compile on first use, as without this module)."""
    try:
        return warm_compiled_rk4()
    except Exception:  # noqa: BLE001 - a warm-up only
        return False


def warm_compiled_corridor() -> bool:
    """Load the compiled corridor cut loop likewise (one edge cut away from a triangle seed)."""
    try:
        kernel = compiled_cut_kernel()
        if kernel is None:
            return False
        seed = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
        kernel(np.array([[[5.0, -5.0], [5.0, 5.0]]]), seed, 4, INSIDE_TOLERANCE_M)
    except Exception:  # noqa: BLE001 - a warm-up only
        return False
    return True


warm_compiled_plant()
warm_compiled_corridor()
