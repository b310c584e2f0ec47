"""The ship's outline in the map frame, for clearance and collision checks (ENU, m).

One definition, in guidance (its corridor and abort use it too): a pentagon, a rectangle aft
tapering to a point at the bow over one beam.
"""

from __future__ import annotations

from ship_guidance.safety import hull_polygon as hull_outline

__all__ = ["hull_outline"]
