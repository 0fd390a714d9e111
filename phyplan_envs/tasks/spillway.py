"""Spillway (held out): slide the puck across a gap on a bridge and off the far edge of a narrow ring, onto a goal on the floor."""
from __future__ import annotations

import math

import numpy as np

from phyplan_envs import catalog
from phyplan_envs.builder import annulus_sector_pieces
from phyplan_envs.task import STANDARD_PUCK, CameraPlacement, Goal, PolarPlace, Slot, Task, polar_goal
from phyplan_envs.tasks.bridge import (BRIDGE_SLOT_RADIUS, GAP_OUTER_RADIUS, LAUNCH_TABLE_RADIUS, LAUNCH_TABLE_TOP,
                                       PLATFORM_TOP, SLOT2_ANGLE)

# The Bridge scene with its landing platform cut down to a quarter-annulus ring (r 0.50-0.75): the puck
# crosses the gap on a bridge, slides across the ring and flies off its outer edge, 0.305 m above the
# floor, onto the goal. A puck that stops on the ring rests at r <= 0.75 and one without a bridge falls
# into the gap (Bridge's steps: no strike of the catalog jumps it), so goals from 0.95 m keep both below
# R = 0.8.
RING_OUTER_RADIUS = 0.75
RING_PIECES = 8
GOAL_DISTANCES = (0.95, 1.3)


class Spillway(Task):
    """Strike a puck across a gap on a bridge and over the far edge of a ring, so that it lands in a goal on the floor.

    ## Description
    Held out: a composition none of the five tasks uses (a bridge, a slide, then a fall off an edge
    and a flight to the floor). A 1 kg puck rests at the centre of the round launch table of Bridge
    (radius 0.25 m, top z = 0.315 m; puck/table pair friction 0.2). In the third quadrant a 0.25 m
    gap (r from 0.25 m to 0.50 m) separates it from a narrow quarter-annulus ring (r from 0.50 m to
    0.75 m, top z = 0.305 m; puck/ring pair friction 0.3). A pendulum in slot 1 strikes the puck
    along u = (sin psi, -cos psi). Slot 2 is the gap at polar angle ``slot2_angle`` alpha (rad), at
    (-0.375 cos alpha, -0.375 sin alpha) m: a bridge there spans the gap with its deck (top z =
    0.31 m) between the table and the ring (aligned with the path when ``slot2_bridge_yaw`` = alpha
    mod pi). Without a bridge on its path the puck falls into the gap: no achievable speed lets it
    jump the gap (Bridge's steps, tested). A puck that crosses the ring fast enough leaves its outer
    edge and falls 0.305 m to the floor, about 0.25 s, landing farther out for a faster puck.

    ## Tools
    ``MultiDiscrete([19, 19])``: slot 1 (above the puck), slot 2 (the gap floor).

    {tool_table}

    ## Action Space
    {action_space_table}

    ## Goal
    A flat red 0.1 m x 0.1 m square on the floor beyond the ring at g = (-d sin a, -d cos a),
    a ~ U(0, pi/2) rad, d ~ U(0.95, 1.3) m.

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
    into the gap or off the ring), or after 4 s of simulated time; the outcome is the puck's (x, y)
    then, m.

    {episode_end}

    ## Info
    {info_table}

    ## Arguments
    {arguments_table}

    ## Version History
    * v0: first release, held out of every agent run until the frozen rerun.
    """

    name = "Spillway"
    held_out = True
    summary = ("Strike the puck off the round table so that it crosses the gap on a bridge, slides over the "
               "narrow ring and flies off its far edge onto the goal on the floor.")
    object = STANDARD_PUCK.at((0.0, 0.0, LAUNCH_TABLE_TOP + STANDARD_PUCK.half_height))
    airborne = False
    slots = (Slot("slot1", "striker", "above the puck: a pendulum mounted there strikes it"),
             Slot("slot2", "surface", "the gap floor at polar angle slot2_angle, radius 0.375",
                  PolarPlace(BRIDGE_SLOT_RADIUS, SLOT2_ANGLE.name, opposite=True)))
    extra_controls = (SLOT2_ANGLE,)
    goal = Goal("marker", 0.0, sampler="g = (-d sin a, -d cos a), a ~ U(0, pi/2), d ~ U(0.95, 1.3)")
    reference_construction = (12, 13)
    # Both cameras stand beyond the ring: from the launch table's side (Bridge's) the ring hides the floor
    # goals just past its edge, and from above the striker's mount hides the puck.
    camera = {"lookat": (-0.5, -0.5, 0.2), "distance": 2.6, "azimuth": 45.0, "elevation": -35.0}
    workspace_camera = CameraPlacement((-1.6, -1.6, 2.0), (-0.5, -0.5, 0.15), fovy=45.0)

    def build_fixtures(self, scene) -> None:
        scene.add_cylinder("launch_table", (0.0, 0.0, LAUNCH_TABLE_TOP / 2), LAUNCH_TABLE_RADIUS,
                           LAUNCH_TABLE_TOP / 2, catalog.LAUNCH_TABLE)
        pieces = annulus_sector_pieces(GAP_OUTER_RADIUS, RING_OUTER_RADIUS, math.pi, 1.5 * math.pi,
                                       0.0, PLATFORM_TOP, RING_PIECES)
        for index, vertices in enumerate(pieces):
            scene.add_convex(f"ring_{index}", vertices, catalog.PLATFORM, "ring")

    def sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        return polar_goal(rng, (0.0, math.pi / 2), GOAL_DISTANCES)
