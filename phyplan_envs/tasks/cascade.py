"""Cascade (held out): drop the ball onto a wedge that sends it onto a second wedge, and from there into the box."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from phyplan_envs.control_layout import Control
from phyplan_envs.task import (STANDARD_BALL, CameraPlacement, FixedPlace, Goal, PolarPlace, Release, Slot, Task,
                               polar_goal)

# One wedge under the drop sends the ball off at most about 0.7 m; goals start well beyond that, where
# only a second rebound can carry the ball.
GOAL_DISTANCES = (0.9, 1.3)
# A pendulum in slot 1 hangs at the origin, and its bob, swinging through the bottom of its arc, could
# bat the falling ball into the box (R 0.995 with pendulum_11 and Bounce's drop range). The bob passes
# the bottom at T/4, 3T/4, ... (T = 1.1-1.3 s over the release range), within about 0.08 s; the ball
# reaches the floor sqrt(2 (h - 0.02) / g) after release, which for h in [1.0, 2.7] falls between the
# first and the second passage for every release angle.
DROP_HEIGHT = Control("drop_height", "m", 1.0, 2.7, "height of the ball centre above the floor when dropped")
SLOT2_RADIUS = Control("slot2_radius", "m", 0.2, 0.8, "distance r of slot 2 from the origin, on the floor")
SLOT2_ANGLE = Control("slot2_angle", "rad", math.pi, 1.5 * math.pi,
                      "polar angle alpha of slot 2: it lies at (r cos alpha, r sin alpha), x, y <= 0")


class Cascade(Task):
    """Drop a ball onto a wedge that sends it onto a second wedge, which throws it into a far box.

    ## Description
    Held out: a composition none of the five tasks uses (two surface slots, two rebounds in one
    flight). A 0.0335 kg ball (radius 0.02 m, the ball of Bounce) is held above the origin and
    dropped from rest at height ``drop_height`` (m, a narrower range than Bounce's: a pendulum there
    cannot meet the falling ball). Slot 1 is the floor at the origin, under the
    ball: a 45-degree wedge there with yaw omega (rad) sends it along (sin omega, -cos omega), fast
    and low, with horizontal speed (1+e)/2 v and vertical speed -(1-e)/2 v (m/s, v the speed at
    impact, e the pair restitution). Slot 2 is the floor at polar (``slot2_radius`` r in m,
    ``slot2_angle`` alpha in rad) in the third quadrant: a second wedge there, its incline facing the
    oncoming ball, turns most of the ball's horizontal speed upward, and the ball flies a high arc
    to the box. One wedge alone lands the ball within about 0.7 m of the origin; the box is farther.

    ## Tools
    ``MultiDiscrete([19, 19])``: slot 1 (the floor at the origin), slot 2 (the floor at (r, alpha)).

    {tool_table}

    ## Action Space
    {action_space_table}

    ## Goal
    An open box (0.1 m x 0.1 m inside, walls 0.02 m high and 0.005 m thick) on the floor at
    g = (-d sin a, -d cos a), a ~ U(0, pi/2) rad, d ~ U(0.9, 1.3) m.

    {success_rule}

    ## Observation Space
    {observation_space_table}

    ``object_start`` is (0, 0, 1.85) m: the ball held above the origin at the middle of the
    drop-height range (the drop height itself is a control).
    No friction, restitution or mass: the description holds their nominal values, ``info`` the
    true ones.

    ## Rewards
    R = 1 - ||p - g|| / ||s0 - g|| on xy (m), p the outcome, s0 = (0, 0) m; unclipped.

    ## Starting State
    The ball at rest at (0, 0, drop_height) m.

    ## Episode End
    A trial ends at the ball's first contact with the floor or the goal box, at rest, or after 4 s of
    simulated time; the outcome is the ball's (x, y) then, m.

    {episode_end}

    ## Info
    {info_table}

    ## Arguments
    {arguments_table}

    ## Version History
    * v0: first release, held out of every agent run until the frozen rerun.
    """

    name = "Cascade"
    held_out = True
    summary = ("Drop the ball onto a wedge that sends it onto a second wedge on the floor, which throws it into "
               "the far open box.")
    object = dataclasses.replace(STANDARD_BALL, mass=0.0335).at((0.0, 0.0, 0.5 * (DROP_HEIGHT.low + DROP_HEIGHT.high)))
    release = Release("drop", DROP_HEIGHT.name)
    airborne = True
    slots = (Slot("slot1", "surface", "the floor at the origin, under the dropped ball", FixedPlace((0.0, 0.0, 0.0))),
             Slot("slot2", "surface", "the floor at polar (slot2_radius, slot2_angle), x, y <= 0",
                  PolarPlace(SLOT2_RADIUS.name, SLOT2_ANGLE.name)))
    extra_controls = (DROP_HEIGHT, SLOT2_RADIUS, SLOT2_ANGLE)
    goal = Goal.open_box(0.0, sampler="g = (-d sin a, -d cos a), a ~ U(0, pi/2), d ~ U(0.9, 1.3)")
    reference_construction = (6, 1)
    camera = {"lookat": (-0.45, -0.45, 0.6), "distance": 3.0, "azimuth": 135.0, "elevation": -15.0}
    workspace_camera = CameraPlacement((1.0, 0.9, 2.2), (-0.5, -0.5, 0.4), fovy=58.0)

    def build_fixtures(self, scene) -> None:
        pass  # the floor and the goal box are added for every task

    def sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        return polar_goal(rng, (0.0, math.pi / 2), GOAL_DISTANCES)
