"""Bridge: slide the puck across a gap on a bridge to a landing platform."""
from __future__ import annotations

import math

import numpy as np

from phyplan_envs import catalog
from phyplan_envs.builder import annulus_sector_pieces
from phyplan_envs.control_layout import Control
from phyplan_envs.task import STANDARD_PUCK, CameraPlacement, Goal, PolarPlace, Slot, Task, polar_goal

LAUNCH_TABLE_RADIUS = 0.25
# The bridge deck top is 0.31 (tool geometry). With 0.01 steps, the launch table above it and the
# platform below it (docs/tasks.md section 5.2), the 0.02 total drop lets the strongest strike
# (about 3.7 m/s) carry the puck over the gap (it clears 0.23 m in the 64 ms it takes to fall
# 0.02 m). Halving both steps to 0.005 means a jump needs over 5 m/s, which no pendulum of the catalog can give.
LAUNCH_TABLE_TOP = 0.315
GAP_OUTER_RADIUS = 0.50
PLATFORM_OUTER_RADIUS = 1.50
PLATFORM_TOP = 0.305
PLATFORM_PIECES = 12
BRIDGE_SLOT_RADIUS = 0.5 * (LAUNCH_TABLE_RADIUS + GAP_OUTER_RADIUS)

SLOT2_ANGLE = Control("slot2_angle", "rad", 0.0, math.pi / 2,
                      "polar angle alpha of slot 2 in the gap, at (-0.375 cos alpha, -0.375 sin alpha)")


class Bridge(Task):
    """Strike a puck off a round table so that it crosses a gap on a bridge and stops in the goal.

    ## Description
    A 1 kg puck rests at the centre of a round launch table (radius 0.25 m, top z = 0.315 m;
    puck/table pair friction 0.2). In the third quadrant a 0.25 m gap (r from 0.25 m to 0.50 m) separates it from
    a quarter-annulus landing platform (r from 0.50 m to 1.50 m, top z = 0.305 m, puck/platform
    friction 0.3). A pendulum in slot 1 strikes the puck along u = (sin psi, -cos psi). Slot 2 is the
    gap at polar angle ``slot2_angle`` alpha (rad), at (-0.375 cos alpha, -0.375 sin alpha) m: a bridge
    there spans the gap with its deck (top z = 0.31 m) 0.005 m below the launch table (aligned with
    the path when ``slot2_bridge_yaw`` = alpha mod pi). Without a bridge on its path the puck falls
    into the gap: no achievable speed lets it jump the gap (tested). The table and platform are
    0.005 m above and below the deck (with 0.01 m the strongest strike jumps the gap: docs/tasks.md
    section 5.2).

    ## Tools
    ``MultiDiscrete([19, 19])``: slot 1 (above the puck), slot 2 (the gap floor).

    {tool_table}

    ## Action Space
    {action_space_table}

    ## Goal
    A flat red 0.1 m x 0.1 m square on the platform at g = (-d sin a, -d cos a), a ~ U(0, pi/2) rad,
    d ~ U(0.65, 1.35) m.

    {success_rule}

    ## Observation Space
    {observation_space_table}

    ``object_start`` is the puck on the launch table, (0, 0, 0.325) m.
    No friction, restitution or mass: the description holds their nominal values, ``info`` the
    true ones.

    ## Rewards
    R = 1 - ||p - g|| / ||s0 - g|| on xy (m), p the outcome, s0 = (0, 0) m; unclipped.

    ## Starting State
    Puck at rest at (0, 0, 0.325) m before every trial.

    ## Episode End
    A trial ends with the puck at rest (after moving), at its first contact with the floor (it fell
    into the gap or off the platform), or after 4 s of simulated time; the outcome is the puck's
    (x, y) then, m.

    {episode_end}

    ## Info
    {info_table}

    ## Arguments
    {arguments_table}

    ## Version History
    * v0: first release. Unlike the original scene the gap cannot be jumped: a bridge is necessary.
    """

    name = "Bridge"
    summary = ("Strike the puck off the round table so that it crosses the gap on a bridge and stops in the "
               "goal on the landing platform.")
    object = STANDARD_PUCK.at((0.0, 0.0, LAUNCH_TABLE_TOP + STANDARD_PUCK.half_height))
    airborne = False
    slots = (Slot("slot1", "striker", "above the puck: a pendulum mounted there strikes it"),
             Slot("slot2", "surface", "the gap floor at polar angle slot2_angle, radius 0.375",
                  PolarPlace(BRIDGE_SLOT_RADIUS, SLOT2_ANGLE.name, opposite=True)))
    extra_controls = (SLOT2_ANGLE,)
    goal = Goal("marker", PLATFORM_TOP, sampler="g = (-d sin a, -d cos a), a ~ U(0, pi/2), d ~ U(0.65, 1.35)")
    reference_construction = (12, 13)
    camera = {"lookat": (-0.6, -0.6, 0.25), "distance": 2.4, "azimuth": 225.0, "elevation": -45.0}
    workspace_camera = CameraPlacement((0.8, 0.8, 1.8), (-0.55, -0.55, 0.3))

    def build_fixtures(self, scene) -> None:
        scene.add_cylinder("launch_table", (0.0, 0.0, LAUNCH_TABLE_TOP / 2), LAUNCH_TABLE_RADIUS,
                           LAUNCH_TABLE_TOP / 2, catalog.LAUNCH_TABLE)
        pieces = annulus_sector_pieces(GAP_OUTER_RADIUS, PLATFORM_OUTER_RADIUS, math.pi, 1.5 * math.pi,
                                       0.0, PLATFORM_TOP, PLATFORM_PIECES)
        for index, vertices in enumerate(pieces):
            scene.add_convex(f"platform_{index}", vertices, catalog.PLATFORM, "platform")

    def sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        return polar_goal(rng, (0.0, math.pi / 2), (0.65, 1.35))
