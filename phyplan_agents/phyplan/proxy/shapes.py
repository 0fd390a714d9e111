"""Proxy shapes of the public scene: fixtures, placed tools and the goal box.

Everything comes from the task description: fixtures, tool geometry and the goal, including the
goal box's wall size (``Goal.wall_height``, ``Goal.wall_half_thickness``).
"""
from __future__ import annotations

import functools

import numpy as np
import torch
from scipy.spatial import ConvexHull

from phyplan_agents.phyplan.proxy.geometry import DTYPE, ConvexShape, PlacedShape
from phyplan_envs.description import Fixture, Goal


@functools.lru_cache(maxsize=None)
def fixture_shape(fixture: Fixture) -> ConvexShape:
    """A box, cylinder or convex fixture as a shape in world coordinates."""
    if fixture.shape == "box":
        return ConvexShape.box(fixture.size, fixture.position)
    if fixture.shape == "cylinder":
        return ConvexShape.cylinder(fixture.size[0], fixture.size[1], fixture.position)
    if fixture.shape == "convex":
        hull = ConvexHull(np.asarray(fixture.size, dtype=float).reshape(-1, 3))
        # Qhull triangulates faces: keep one half-space per distinct plane.
        equations = np.unique(np.round(hull.equations, 9), axis=0)
        return ConvexShape.from_planes(torch.tensor(equations[:, :3], dtype=DTYPE),
                                       torch.tensor(-equations[:, 3], dtype=DTYPE))
    raise ValueError(f"proxy: cannot model a {fixture.shape} fixture ({fixture.name})")


def fixture_obstacles(fixtures: tuple[Fixture, ...], n: int, object_restitution: float) -> list[PlacedShape]:
    """Every fixture as a fixed shape, with its nominal pair restitution (the mean rule); a terminal
    fixture ends the flight."""
    return [PlacedShape.fixed(fixture_shape(f), n, 0.5 * (f.material.restitution + object_restitution),
                              terminal=f.terminal) for f in fixtures]


def wedge_shapes(geometry: dict[str, float], position: torch.Tensor, yaw: torch.Tensor, present: torch.Tensor,
                 restitution: torch.Tensor) -> list[PlacedShape]:
    """A wedge standing at ``position``: its incline (with the back wall) and its base plate, both of
    the impact contact class (``phyplan_envs.scene.IMPACT_TOOLS``)."""
    half_width, thickness = geometry["plate_side"] / 2, geometry["plate_thickness"]
    incline = ConvexShape.wedge_incline(half_width, thickness, geometry["incline_half_span"])
    plate = ConvexShape.box((half_width, half_width, thickness / 2), (0.0, 0.0, thickness / 2))
    return [PlacedShape(shape, position, yaw, present, restitution, impact=True) for shape in (incline, plate)]


def bridge_deck_shape(geometry: dict[str, float], position: torch.Tensor, yaw: torch.Tensor, present: torch.Tensor,
                      restitution: torch.Tensor) -> PlacedShape:
    """The deck of a bridge standing at ``position`` (its rails and stands are left out)."""
    half_thickness = geometry["deck_thickness"] / 2
    deck = ConvexShape.box((geometry["deck_length"] / 2, geometry["deck_width"] / 2, half_thickness),
                           (0.0, 0.0, geometry["deck_top"] - half_thickness))
    return PlacedShape(deck, position, yaw, present, restitution)


def goal_box_walls(goal: torch.Tensor, box: Goal) -> list[PlacedShape]:
    """The four walls of the open goal ``box`` centred at ``goal`` (N, 2), as terminal shapes."""
    n, height = len(goal), box.height
    h, t, wall = box.half_size, box.wall_half_thickness, box.wall_height / 2
    walls = (((0.0, h + t), (h + 2 * t, t)), ((0.0, -h - t), (h + 2 * t, t)),
             ((h + t, 0.0), (t, h)), ((-h - t, 0.0), (t, h)))
    base = torch.cat([goal, torch.full((n, 1), height, dtype=DTYPE)], dim=1)
    return [PlacedShape(ConvexShape.box((sx, sy, wall), (cx, cy, wall)), base, torch.zeros(n, dtype=DTYPE),
                        torch.ones(n, dtype=torch.bool), torch.zeros(n, dtype=DTYPE), terminal=True, axis_aligned=True)
            for (cx, cy), (sx, sy) in walls]
