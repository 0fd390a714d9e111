"""Causeway (held out): slide the puck across two gaps on two bridges, by way of a middle ring, to a far platform."""
from __future__ import annotations

import math

import numpy as np

from phyplan_envs import catalog
from phyplan_envs.builder import annulus_sector_pieces
from phyplan_envs.control_layout import Control
from phyplan_envs.task import STANDARD_PUCK, CameraPlacement, Goal, PolarPlace, Slot, Task, polar_goal
from phyplan_envs.tasks.bridge import (BRIDGE_SLOT_RADIUS, GAP_OUTER_RADIUS, LAUNCH_TABLE_RADIUS, LAUNCH_TABLE_TOP,
                                       PLATFORM_PIECES, PLATFORM_TOP)

# The Bridge scene with a second gap: launch table (r < 0.25, top 0.315), gap 1 (0.25-0.50), a middle
# ring (0.50-0.75) flush with the bridge decks (top 0.31), gap 2 (0.75-1.00), the far platform
# (1.00-1.75, top 0.305). Each gap is crossed on a bridge (deck 0.25 long, the gap's width); the
# 5 mm drops (table to ring, ring to platform) are those of Bridge, which no strike of the catalog
# can jump across a 0.25 m gap (docs/tasks.md section 5.2).
RING_OUTER_RADIUS = 0.75
RING_TOP = 0.31
FAR_INNER_RADIUS = 1.0
FAR_OUTER_RADIUS = 1.75
RING_PIECES = 8
SLOT3_RADIUS = 0.5 * (RING_OUTER_RADIUS + FAR_INNER_RADIUS)
# A puck that leaves the ring without a bridge in gap 2 lands on the gap's floor short of r = 1.0; goals
# from 1.25 m keep that below R = 0.8.
GOAL_DISTANCES = (1.25, 1.65)

# One angle places both gap slots: the puck's path is a straight ray, so two bridges in series lie on one
# ray (a second angle would only add a way to miss it).
GAP_ANGLE = Control("gap_angle", "rad", 0.0, math.pi / 2,
                    "polar angle alpha of both gap slots: slot 2 at (-0.375 cos alpha, -0.375 sin alpha), "
                    "slot 3 at (-0.875 cos alpha, -0.875 sin alpha)")


class Causeway(Task):
    """Strike a puck so that it crosses two gaps on two bridges and stops in the goal on the far platform.

    ## Description
    Held out: a composition none of the five tasks uses (two bridges in series, a slide between
    them). A 1 kg puck rests at the centre of the round launch table of Bridge (radius 0.25 m, top
    z = 0.315 m; puck/table pair friction 0.2). In the third quadrant gap 1 (r from 0.25 m to 0.50 m)
    separates it from a quarter-annulus middle ring (r from 0.50 m to 0.75 m, top z = 0.31 m, flush
    with a bridge deck; pair friction 0.3), and gap 2 (r from 0.75 m to 1.00 m) the ring from the far
    platform (r from 1.00 m to 1.75 m, top z = 0.305 m; pair friction 0.3). A pendulum in slot 1
    strikes the puck along u = (sin psi, -cos psi). Both gap slots lie on the ray at polar angle
    ``gap_angle`` alpha (rad): slot 2 in gap 1 at (-0.375 cos alpha, -0.375 sin alpha) m, slot 3 in
    gap 2 at (-0.875 cos alpha, -0.875 sin alpha) m. A bridge in each spans its gap (aligned with the
    path when its yaw is alpha mod pi). Without a bridge on its path the puck falls into the gap:
    neither gap can be jumped (tested).

    ## Tools
    ``MultiDiscrete([19, 19, 19])``: slot 1 (above the puck), slot 2 (gap 1's floor), slot 3
    (gap 2's floor).

    {tool_table}

    ## Action Space
    {action_space_table}

    ## Goal
    A flat red 0.1 m x 0.1 m square on the far platform at g = (-d sin a, -d cos a), a ~ U(0, pi/2)
    rad, d ~ U(1.25, 1.65) m.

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
    into a gap or off a platform), or after 4 s of simulated time; the outcome is the puck's (x, y)
    then, m.

    {episode_end}

    ## Info
    {info_table}

    ## Arguments
    {arguments_table}

    ## Version History
    * v0: first release, held out of every agent run until the frozen rerun.
    """

    name = "Causeway"
    held_out = True
    summary = ("Strike the puck off the round table so that it crosses two gaps on two bridges, by way of a "
               "middle ring, and stops in the goal on the far platform.")
    object = STANDARD_PUCK.at((0.0, 0.0, LAUNCH_TABLE_TOP + STANDARD_PUCK.half_height))
    airborne = False
    slots = (Slot("slot1", "striker", "above the puck: a pendulum mounted there strikes it"),
             Slot("slot2", "surface", "gap 1's floor at polar angle gap_angle, radius 0.375",
                  PolarPlace(BRIDGE_SLOT_RADIUS, GAP_ANGLE.name, opposite=True)),
             Slot("slot3", "surface", "gap 2's floor at polar angle gap_angle, radius 0.875",
                  PolarPlace(SLOT3_RADIUS, GAP_ANGLE.name, opposite=True)))
    extra_controls = (GAP_ANGLE,)
    goal = Goal("marker", PLATFORM_TOP, sampler="g = (-d sin a, -d cos a), a ~ U(0, pi/2), d ~ U(1.25, 1.65)")
    reference_construction = (12, 13, 14)
    camera = {"lookat": (-0.8, -0.8, 0.25), "distance": 3.2, "azimuth": 225.0, "elevation": -45.0}
    workspace_camera = CameraPlacement((0.9, 0.9, 2.4), (-0.8, -0.8, 0.3), fovy=58.0)

    def build_fixtures(self, scene) -> None:
        scene.add_cylinder("launch_table", (0.0, 0.0, LAUNCH_TABLE_TOP / 2), LAUNCH_TABLE_RADIUS,
                           LAUNCH_TABLE_TOP / 2, catalog.LAUNCH_TABLE)
        rings = (("ring", GAP_OUTER_RADIUS, RING_OUTER_RADIUS, RING_TOP, RING_PIECES),
                 ("platform", FAR_INNER_RADIUS, FAR_OUTER_RADIUS, PLATFORM_TOP, PLATFORM_PIECES))
        for fixture, inner, outer, top, pieces in rings:
            for index, vertices in enumerate(annulus_sector_pieces(inner, outer, math.pi, 1.5 * math.pi,
                                                                   0.0, top, pieces)):
                scene.add_convex(f"{fixture}_{index}", vertices, catalog.PLATFORM, fixture)

    def sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        return polar_goal(rng, (0.0, math.pi / 2), GOAL_DISTANCES)
