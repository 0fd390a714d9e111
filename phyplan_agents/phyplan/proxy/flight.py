"""A ball's flight among the scene's shapes, from release to its first terminal contact, batched.

Each segment of the flight: find the first shape the ball touches (closed-form hit test,
:func:`~phyplan_agents.phyplan.proxy.geometry.first_touch`), move the ball there with the throwing PINN,
then either stop (a terminal shape: the floor, the goal box) or bounce off the touched face with
the collision skill and start the next segment. Only the candidates still flying are computed in
a segment, and a shape is only tested for the candidates whose flight down to the floor passes
near it (the flight's bounding box against the shape's bounding box or sphere).
"""
from __future__ import annotations

import math

import torch

from phyplan_agents.phyplan.proxy.geometry import DTYPE, ConvexShape, PlacedShape, first_touch
from phyplan_agents.phyplan.proxy.skill_set import SkillSet

FLOOR = ConvexShape.from_faces([((0.0, 0.0, 1.0), (0.0, 0.0, 0.0))])  # the half-space z <= 0
MAX_SEGMENTS = 5


def fly(skills: SkillSet, position: torch.Tensor, velocity: torch.Tensor, shapes: list[PlacedShape],
        radius: float, gravity: float, max_segments: int = MAX_SEGMENTS) -> tuple[torch.Tensor, torch.Tensor]:
    """Where each ball first touches a terminal shape: xy (N, 2), and whether it did (N,).

    ``shapes`` must include a terminal floor (:func:`floor`) so that every flight ends; a ball
    still bouncing after ``max_segments`` segments (e.g. on a bridge deck) reports where it is.
    """
    position, velocity = position.clone(), velocity.clone()
    done = torch.zeros(len(position), dtype=torch.bool)
    for _ in range(max_segments):
        rows = torch.nonzero(~done).squeeze(1)
        if len(rows) == 0:
            break
        p, v = position[rows], velocity[rows]
        times, normals, terminal, restitution, impact = _next_touch([s.subset(rows) for s in shapes], p, v, radius,
                                                                    gravity)
        p, v = skills.flight.advance(p, v, times)
        bounce = ~terminal
        if bool(bounce.any()):
            p[bounce], v[bounce] = skills.collision.bounce(p[bounce], v[bounce], normals[bounce], restitution[bounce],
                                                           gravity, impact[bounce])
        position[rows], velocity[rows] = p, v
        done[rows] = terminal
    return position[:, :2], done


def floor(n: int) -> PlacedShape:
    """The floor (z = 0) as a terminal shape."""
    return PlacedShape.fixed(FLOOR, n, restitution=0.0, terminal=True)


def _reach(position: torch.Tensor, velocity: torch.Tensor, radius: float, gravity: float
           ) -> tuple[torch.Tensor, torch.Tensor]:
    """Bounding box (N, 3) low and high of each flight from now until the ball reaches the floor."""
    height = (position[:, 2] - radius).clamp(min=0.0)
    vz = velocity[:, 2]
    floor_time = (vz + (vz ** 2 + 2 * gravity * height).sqrt()) / gravity
    end = position + velocity * floor_time[:, None]
    low, high = torch.minimum(position, end), torch.maximum(position, end)
    low[:, 2] = radius
    high[:, 2] = position[:, 2] + vz.clamp(min=0.0) ** 2 / (2 * gravity)
    return low, high


def _next_touch(shapes: list[PlacedShape], position: torch.Tensor, velocity: torch.Tensor, radius: float,
                gravity: float) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Time, face normal, terminal flag, nominal restitution and impact-class flag of each ball's next touch."""
    n = len(position)
    best_time = torch.full((n,), math.inf, dtype=DTYPE)
    best_normal = torch.zeros(n, 3, dtype=DTYPE)
    terminal = torch.zeros(n, dtype=torch.bool)
    restitution = torch.zeros(n, dtype=DTYPE)
    impact = torch.zeros(n, dtype=torch.bool)
    low, high = _reach(position, velocity, radius, gravity)
    for placed in shapes:
        rows = torch.nonzero(placed.may_touch(low, high, radius)).squeeze(1)
        if len(rows) == 0:
            continue
        time, normal = first_touch(placed.subset(rows), position[rows], velocity[rows], radius, gravity)
        sooner = time < best_time[rows]
        chosen = rows[sooner]
        best_time[chosen] = time[sooner]
        best_normal[chosen] = normal[sooner]
        terminal[chosen] = placed.terminal
        restitution[chosen] = placed.restitution[rows][sooner]
        impact[chosen] = placed.impact
    # A flight that touches nothing (impossible with a floor) ends where it is.
    no_touch = ~torch.isfinite(best_time)
    return (torch.where(no_touch, torch.zeros_like(best_time), best_time), best_normal, terminal | no_touch, restitution,
            impact)
