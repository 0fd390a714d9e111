"""Proxies of the sliding tasks: Slide and Bridge (a struck puck sliding over surfaces in stages).

The puck moves in a straight line from the strike (swing + collision skills); on each surface it
slides with the pair friction of that surface (sliding skill: where it stops, or how fast it is
when it reaches the surface's end) and then either stops there, moves on to the next surface, or
leaves the surfaces and falls (throwing skill) until it touches the floor.

* Slide: one surface, the table (friction = the material choice). Past its edge the puck falls.
* Bridge: the round launch table (to its rim), then, if a bridge in slot 2 lies under the path
  (the path's lateral offset from the deck axis within half the deck width less the puck radius),
  its deck: the rails keep the puck on it (the lateral motion is folded between them, and each
  rail hit keeps the lateral speed times the restitution), then the landing platform from the deck's far end (to its outer rim). Without a deck
  under the path, or if the deck ends short of the platform, the puck falls into the gap, where
  the platform's inner wall stops it. Drops of a few mm between surfaces are ignored: while it
  hops the puck gets, on average, the same friction impulse per unit time as while it slides.
"""
from __future__ import annotations

import math

import numpy as np
import torch

from phyplan_agents.phyplan.proxy.base import GRAVITY, Proxy
from phyplan_agents.phyplan.proxy.flight import fly, floor
from phyplan_agents.phyplan.proxy.geometry import DTYPE, PlacedShape, rotate_z
from phyplan_agents.phyplan.proxy.shapes import fixture_shapes
from phyplan_envs.description import ToolKind

DECK_ENTRY_TOLERANCE = 0.01  # m: the round table's rim may stop this short of the deck's straight end


def _ray_exit_circle(origin: torch.Tensor, direction: torch.Tensor, radius: float | torch.Tensor) -> torch.Tensor:
    """Distance along unit ``direction`` from ``origin`` (inside) to the circle of ``radius`` about (0, 0)."""
    along = (origin * direction).sum(dim=1)
    return -along + (along ** 2 - (origin ** 2).sum(dim=1) + radius ** 2).clamp(min=0.0).sqrt()


def _ray_exit_rectangle(origin: torch.Tensor, direction: torch.Tensor, low: torch.Tensor, high: torch.Tensor
                        ) -> torch.Tensor:
    """Distance along ``direction`` from ``origin`` (inside) to the boundary of the box [low, high]."""
    bound = torch.where(direction > 0, high, low)
    steps = (bound - origin) / torch.where(direction.abs() > 1e-12, direction, torch.full_like(direction, 1e-12))
    return torch.where(direction.abs() > 1e-12, steps, torch.full_like(steps, math.inf)).min(dim=1).values


def _planar_state(xy: torch.Tensor, height: float, speed: torch.Tensor, direction: torch.Tensor
                  ) -> tuple[torch.Tensor, torch.Tensor]:
    """A puck at ``xy`` and ``height`` moving horizontally: position and velocity (N, 3)."""
    n = len(xy)
    position = torch.cat([xy, torch.full((n, 1), height, dtype=DTYPE)], dim=1)
    velocity = torch.cat([speed[:, None] * direction, torch.zeros(n, 1, dtype=DTYPE)], dim=1)
    return position, velocity


class _SlidingProxy(Proxy):
    """Shared by the puck tasks: the strike glide, one sliding stage, falls."""

    def glide(self, speed: torch.Tensor) -> torch.Tensor:
        """Distance a just-struck puck hops, friction-free, before it slides (collision skill)."""
        return self.skills.collision.strike_glide * speed ** 2

    def stage(self, friction: torch.Tensor, speed: torch.Tensor, length: torch.Tensor
              ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """A surface of ``length`` along the path: (stops on it, stop distance, speed at its end)."""
        stop = self.skills.sliding.stop_distance(friction, speed)
        return stop < length, stop, self.skills.sliding.speed_after(friction, speed, length)

    def fall(self, position: torch.Tensor, velocity: torch.Tensor, shapes: list[PlacedShape]) -> torch.Tensor:
        """Where falling pucks first touch the floor (xy)."""
        return fly(self.skills, position, velocity, shapes + [floor(len(position))], self.description.object.radius,
                   GRAVITY)[0]


class SlideProxy(_SlidingProxy):
    """Slide: strike the puck along the table (friction chosen), maybe over its edge."""

    def __init__(self, description, skills=None):
        super().__init__(description, skills)
        choice = description.material_choices[0]
        table = next(f for f in description.fixtures if f.name == choice.fixture)
        centre, half = torch.tensor(table.position, dtype=DTYPE), torch.tensor(table.size, dtype=DTYPE)
        self.table_low, self.table_high = (centre - half)[:2], (centre + half)[:2]
        self.table_frictions = torch.tensor(choice.frictions, dtype=DTYPE)

    def _simulate(self, tools, controls, goal):
        speed, direction = self.strike(tools, controls)
        friction = self.pair_friction(self.table_frictions[tools[:, len(self.description.slots)]])
        start = self.start[:2].expand(len(tools), 2)
        edge = _ray_exit_rectangle(start, direction, self.table_low, self.table_high)
        glide = torch.minimum(self.glide(speed), edge)
        stops, stop, edge_speed = self.stage(friction, speed, edge - glide)
        outcome = start + (glide + stop)[:, None] * direction
        falls = ~stops
        if bool(falls.any()):
            position, velocity = _planar_state(start[falls] + edge[falls, None] * direction[falls],
                                               float(self.start[2]), edge_speed[falls], direction[falls])
            outcome[falls] = self.fall(position, velocity, [])
        return outcome


class BridgeProxy(_SlidingProxy):
    """Bridge: launch table, then a bridge deck across the gap (or the gap), then the platform."""

    def __init__(self, description, skills=None):
        super().__init__(description, skills)
        table = next(f for f in description.fixtures if f.name == "launch_table")
        self.table_radius = float(table.size[0])
        self.table_friction = self.pair_friction(table.material.friction)
        self.table_restitution = 0.5 * (table.material.restitution + description.object.material.restitution)
        pieces = [f for f in description.fixtures if f.name == "platform"]
        vertices = np.concatenate([np.reshape(f.size, (-1, 3)) for f in pieces])
        radii = np.hypot(vertices[:, 0], vertices[:, 1])
        angles = np.mod(np.arctan2(vertices[:, 1], vertices[:, 0]), 2 * math.pi)
        self.platform_inner = float(radii.min())
        self.platform_angles = (float(angles.min()), float(angles.max()))
        # The outer rim is a polygon of tangents to the outer circle: its corners lie 1/cos(half a piece) out.
        half_piece = (self.platform_angles[1] - self.platform_angles[0]) / (2 * len(pieces))
        self.platform_outer = float(radii.max()) * math.cos(half_piece)
        self.platform_top = float(vertices[:, 2].max())
        self.platform_friction = self.pair_friction(pieces[0].material.friction)
        self.platform_restitution = 0.5 * (pieces[0].material.restitution + description.object.material.restitution)
        self.slot_radius = 0.5 * (self.table_radius + self.platform_inner)
        bridge = description.tool_geometry["bridge"]
        self.deck_half_length = bridge["deck_length"] / 2
        self.deck_lane = bridge["deck_width"] / 2 - description.object.radius
        self.deck_height = bridge["deck_top"] + description.object.half_height
        self.table_height = float(self.start[2])

    def _simulate(self, tools, controls, goal):
        n = len(tools)
        speed, direction = self.strike(tools, controls)
        start = self.start[:2].expand(n, 2)
        # 1. the launch table, to its rim
        rim = _ray_exit_circle(start, direction, self.table_radius)
        glide = torch.minimum(self.glide(speed), rim)
        stops_on_table, stop, rim_speed = self.stage(torch.full((n,), self.table_friction, dtype=DTYPE), speed,
                                                     rim - glide)
        outcome = start + (glide + stop)[:, None] * direction
        rim_point = start + rim[:, None] * direction
        # 2. the deck, if one lies under the path at the rim (deck frame: x along the deck, travel towards +x)
        angle, yaw = self.control(controls, "slot2_angle"), self.control(controls, "slot2_bridge_yaw")
        centre = -self.slot_radius * torch.stack([torch.cos(angle), torch.sin(angle)], dim=1)
        local_point, local_direction = self._to_deck(rim_point - centre, yaw), self._to_deck(direction, yaw)
        backwards = local_direction[:, 0] < 0  # the deck is symmetric: look at it from the other end
        local_point = torch.where(backwards[:, None], -local_point, local_point)
        local_direction = torch.where(backwards[:, None], -local_direction, local_direction)
        on_deck = (self.is_kind(tools, 1, ToolKind.BRIDGE) & (local_point[:, 1].abs() <= self.deck_lane)
                   & (local_point[:, 0] >= -self.deck_half_length - DECK_ENTRY_TOLERANCE)
                   & (local_point[:, 0] < self.deck_half_length) & (local_direction[:, 0] > 1e-3))
        path = (self.deck_half_length - local_point[:, 0]).clamp(min=0.0) / local_direction[:, 0].clamp(min=1e-3)
        deck_friction = self.pair_friction(self.tool_friction[tools[:, 1]])
        stops_on_deck, deck_stop, end_speed = self.stage(deck_friction, rim_speed, path)

        # Each rail hit keeps the lateral speed times the puck/rail restitution (collision skill).
        rail_restitution = self.skills.collision.restitution(self.pair_restitution(tools[:, 1]),
                                                             rim_speed * local_direction[:, 1].abs())

        def deck_to_world(distance: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
            """Point and direction after ``distance`` along the (rail-folded) deck path."""
            lateral, rail_hits = self._fold(local_point[:, 1] + distance * local_direction[:, 1])
            point = torch.stack([local_point[:, 0] + distance * local_direction[:, 0], lateral], dim=1)
            mirrored = torch.where(torch.remainder(rail_hits, 2) == 1, -1.0, 1.0)
            heading = torch.stack([local_direction[:, 0],
                                   mirrored * rail_restitution ** rail_hits * local_direction[:, 1]], dim=1)
            heading = heading / heading.norm(dim=1, keepdim=True)
            sign = torch.where(backwards, -1.0, 1.0)[:, None]
            return self._from_deck(sign * point, yaw) + centre, self._from_deck(sign * heading, yaw)

        deck_stop_point, _ = deck_to_world(deck_stop)
        deck_end, deck_heading = deck_to_world(path)
        # 3. the platform, from the deck's far end to its outer rim
        end_radius = deck_end.norm(dim=1)
        end_angle = torch.remainder(torch.atan2(deck_end[:, 1], deck_end[:, 0]), 2 * math.pi)
        reaches_platform = ((end_radius >= self.platform_inner - DECK_ENTRY_TOLERANCE)
                            & (end_angle >= self.platform_angles[0]) & (end_angle <= self.platform_angles[1]))
        outer = _ray_exit_circle(deck_end, deck_heading, self.platform_outer)
        stops_on_platform, platform_stop, outer_speed = self.stage(
            torch.full((n,), self.platform_friction, dtype=DTYPE), end_speed, outer)
        # Which stage each candidate ends in, and the falls (first matching case wins).
        moving = speed > 0
        case_table = moving & stops_on_table
        case_gap = moving & ~stops_on_table & ~on_deck
        case_deck = moving & ~stops_on_table & on_deck & stops_on_deck
        case_deck_gap = moving & ~stops_on_table & on_deck & ~stops_on_deck & ~reaches_platform
        case_platform = moving & ~stops_on_table & on_deck & ~stops_on_deck & reaches_platform
        outcome = torch.where(case_table[:, None], outcome, start)
        outcome = torch.where(case_deck[:, None], deck_stop_point, outcome)
        outcome = torch.where((case_platform & stops_on_platform)[:, None],
                              deck_end + platform_stop[:, None] * deck_heading, outcome)
        falls = [(case_gap, rim_point, self.table_height, rim_speed, direction),
                 (case_deck_gap, deck_end, self.deck_height, end_speed, deck_heading),
                 (case_platform & ~stops_on_platform, deck_end + outer[:, None] * deck_heading,
                  self.platform_top + self.description.object.half_height, outer_speed, deck_heading)]
        falling = torch.zeros(n, dtype=torch.bool)
        for rows, *_ in falls:
            falling |= rows
        if bool(falling.any()):
            position = torch.zeros(n, 3, dtype=DTYPE)
            velocity = torch.zeros(n, 3, dtype=DTYPE)
            for rows, point, height, fall_speed, heading in falls:
                p, v = _planar_state(point, height, fall_speed, heading)
                position = torch.where(rows[:, None], p, position)
                velocity = torch.where(rows[:, None], v, velocity)
            count = int(falling.sum())
            obstacles = (fixture_shapes(self.description.fixtures, "platform", count, self.platform_restitution)
                         + fixture_shapes(self.description.fixtures, "launch_table", count, self.table_restitution))
            outcome[falling] = self.fall(position[falling], velocity[falling], obstacles)
        return outcome

    def _fold(self, lateral: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Fold an unobstructed lateral offset between the rails; also how many rail hits that took.

        The fold is that of elastic hits; the heading's loss of lateral speed is applied apart.
        """
        lane = self.deck_lane
        shifted = lateral + lane
        bounces = torch.floor(shifted / (2 * lane))
        within = shifted - 2 * lane * bounces
        odd = torch.remainder(bounces, 2) == 1
        return torch.where(odd, 2 * lane - within, within) - lane, bounces.abs()

    @staticmethod
    def _to_deck(vectors: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
        return rotate_z(torch.cat([vectors, torch.zeros(len(vectors), 1, dtype=DTYPE)], dim=1), -yaw)[:, :2]

    @staticmethod
    def _from_deck(vectors: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
        return rotate_z(torch.cat([vectors, torch.zeros(len(vectors), 1, dtype=DTYPE)], dim=1), yaw)[:, :2]
