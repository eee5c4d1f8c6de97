"""The gangway in the 3-D view: a handle updated from the landing assist's solution.

The assist (issue 10) computes a solution; the scene only draws it. ``GangwayView.update``
takes a dict in B (the gangway is mounted on the vessel)::

    {"base_b": [x, y, z],          # slew/luff pivot, m
     "slew_deg": .., "luff_deg": ..,  # slew + = ccw from B's +x; luff + = tip up
     "telescope_m": ..,            # pivot to tip, m
     "ok": bool,                   # within the L-Type V4 envelope (drawn green, else amber)
     "state": "green"|"amber"|"red"}  # optional: the assist's state, drawn in its colour

or None to hide it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

OK_COLOUR = (60, 210, 90)
WARN_COLOUR = (240, 170, 30)
RED_COLOUR = (230, 50, 50)
STATE_COLOURS = {"green": OK_COLOUR, "amber": WARN_COLOUR, "red": RED_COLOUR}


def gangway_segments(solution: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """(pivot (3,), tip (3,)) in B of a solution dict (see module docstring)."""
    base = np.asarray(solution.get("base_b", (0.0, 0.0, 0.0)), dtype=np.float64).reshape(3)
    slew = math.radians(float(solution.get("slew_deg", 0.0)))
    luff = math.radians(float(solution.get("luff_deg", 0.0)))
    length = float(solution.get("telescope_m", 0.0))
    direction = np.array([
        math.cos(luff) * math.cos(slew), math.cos(luff) * math.sin(slew), math.sin(luff)
    ])
    return base, base + length * direction


class GangwayView:
    """Scene node of the gangway, created once, hidden until a solution arrives."""

    def __init__(self, scene: Any, name: str) -> None:
        self._boom = scene.add_line_segments(
            f"{name}/boom", points=np.zeros((1, 2, 3), np.float32), colors=OK_COLOUR,
            thickness=6.0, thickness_units="screen", visible=False,
        )
        self._tip = scene.add_icosphere(f"{name}/tip", radius=0.15, color=OK_COLOUR,
                                        visible=False)
        self.solution: dict[str, Any] | None = None

    def update(self, solution: Mapping[str, Any] | None) -> None:
        """Draw ``solution`` (dict in B) or hide the gangway for None."""
        self.solution = None if solution is None else dict(solution)
        if solution is None:
            self._boom.visible = False
            self._tip.visible = False
            return
        base, tip = gangway_segments(solution)
        colour = STATE_COLOURS.get(str(solution.get("state")),
                                   OK_COLOUR if solution.get("ok", True) else WARN_COLOUR)
        self._boom.points = np.array([[base, tip]], dtype=np.float32)
        self._boom.colors = np.array([[colour, colour]], dtype=np.uint8)
        self._tip.position = tip
        self._tip.color = colour
        self._boom.visible = True
        self._tip.visible = True
