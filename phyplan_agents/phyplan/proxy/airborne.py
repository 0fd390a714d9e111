"""Proxies of the airborne tasks: Launch, Ricochet (a ball struck off the pillar) and Bounce (a drop).

Interaction logic, all from the public description:

* Launch / Ricochet: a pendulum in slot 1 strikes the ball (swing + collision skills) along
  u = (sin psi, -cos psi); the ball slides without friction over the pillar top and starts to fly
  where its centre passes the top face's edge; it then flies among the pillar, the slot-2 tool
  (Ricochet: a wedge's incline, back wall and plate, or a bridge deck) and the goal box until it
  first touches the floor or the box.
* Bounce: the ball falls from rest at (0, 0, drop_height) onto the slot-1 tool (a wedge or a
  bridge deck at the origin), bounces, and flies on to the floor or the box.

Pendulums standing on a surface slot are not modelled (their bob rarely meets the ball).
"""
from __future__ import annotations

import torch

from phyplan_agents.phyplan.proxy.base import GRAVITY, Proxy
from phyplan_agents.phyplan.proxy.flight import fly, floor
from phyplan_agents.phyplan.proxy.geometry import DTYPE, PlacedShape
from phyplan_agents.phyplan.proxy.shapes import bridge_deck_shape, fixture_shapes, goal_box_walls, wedge_shapes
from phyplan_envs.description import ToolKind


class _AirborneProxy(Proxy):
    """Shared by the ball tasks: the terminal shapes (floor, goal box) and tools standing in a slot."""

    def terminal_shapes(self, n: int, goal: torch.Tensor | None) -> list[PlacedShape]:
        shapes = [floor(n)]
        if goal is not None and self.description.goal.kind == "box":
            shapes += goal_box_walls(goal, self.description.goal)
        return shapes

    def standing_tool_shapes(self, tools: torch.Tensor, controls: torch.Tensor, slot: int,
                             anchor: torch.Tensor) -> list[PlacedShape]:
        """A wedge or a bridge standing with its base at ``anchor`` (N, 3) in slot ``slot``."""
        name, option = self.description.slots[slot].name, tools[:, slot]
        restitution = self.pair_restitution(option)
        geometry = self.description.tool_geometry
        return [*wedge_shapes(geometry["wedge"], anchor, self.control(controls, f"{name}_wedge_yaw"),
                              self.is_kind(tools, slot, ToolKind.WEDGE), restitution),
                bridge_deck_shape(geometry["bridge"], anchor, self.control(controls, f"{name}_bridge_yaw"),
                                  self.is_kind(tools, slot, ToolKind.BRIDGE), restitution)]

    def fly_from(self, position: torch.Tensor, velocity: torch.Tensor, shapes: list[PlacedShape]) -> torch.Tensor:
        return fly(self.skills, position, velocity, shapes, self.description.object.radius, GRAVITY)[0]


class PillarLaunchProxy(_AirborneProxy):
    """Launch (and, with its slot-2 tools, Ricochet): strike the ball off the pillar."""

    def __init__(self, description, skills=None):
        super().__init__(description, skills)
        pillar = next(f for f in description.fixtures if f.name == "pillar")
        self.pillar_half_size = torch.tensor(pillar.size[:2], dtype=DTYPE)
        self.pillar_restitution = 0.5 * (pillar.material.restitution + description.object.material.restitution)

    def surface_slot_shapes(self, tools: torch.Tensor, controls: torch.Tensor) -> list[PlacedShape]:
        """Tools in the task's surface slots (none in Launch)."""
        return []

    def _simulate(self, tools, controls, goal):
        n = len(tools)
        speed, direction = self.strike(tools, controls)
        # Frictionless top: the ball keeps its speed until its centre passes the top face's edge.
        edge = (self.pillar_half_size / direction.abs().clamp(min=1e-9)).min(dim=1).values
        position = self.start.expand(n, 3).clone()
        position[:, :2] += edge[:, None] * direction
        velocity = torch.cat([speed[:, None] * direction, torch.zeros(n, 1, dtype=DTYPE)], dim=1)
        shapes = (fixture_shapes(self.description.fixtures, "pillar", n, self.pillar_restitution)
                  + self.surface_slot_shapes(tools, controls) + self.terminal_shapes(n, goal))
        landed = self.fly_from(position, velocity, shapes)
        return torch.where((speed > 0)[:, None], landed, self.start[:2])


class RicochetProxy(PillarLaunchProxy):
    """Ricochet: Launch plus a tool standing on the floor at polar (slot2_radius, slot2_angle)."""

    def surface_slot_shapes(self, tools, controls):
        radius, angle = self.control(controls, "slot2_radius"), self.control(controls, "slot2_angle")
        anchor = torch.stack([radius * torch.cos(angle), radius * torch.sin(angle), torch.zeros_like(radius)], dim=1)
        return self.standing_tool_shapes(tools, controls, 1, anchor)


class BounceProxy(_AirborneProxy):
    """Bounce: drop the ball from ``drop_height`` above the origin onto the slot-1 tool."""

    def _simulate(self, tools, controls, goal):
        n = len(tools)
        position = self.start.expand(n, 3).clone()
        position[:, 2] = self.control(controls, "drop_height")
        velocity = torch.zeros(n, 3, dtype=DTYPE)
        anchor = torch.zeros(n, 3, dtype=DTYPE)  # slot 1 is the floor at the origin
        shapes = self.standing_tool_shapes(tools, controls, 0, anchor) + self.terminal_shapes(n, goal)
        return self.fly_from(position, velocity, shapes)
