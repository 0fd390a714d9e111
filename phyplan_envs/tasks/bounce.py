"""Bounce: drop the ball onto a wedge so that it bounces into the box."""
from __future__ import annotations

import dataclasses

import numpy as np

from phyplan_envs.control_layout import Control
from phyplan_envs.task import STANDARD_BALL, CameraPlacement, FixedPlace, Goal, Release, Slot, Task

DROP_HEIGHT = Control("drop_height", "m", 0.4, 3.4, "height of the ball centre above the floor when dropped")
GOAL_HALF_RANGE = 0.45
GOAL_MIN_OFFSET = 0.15


class Bounce(Task):
    """Drop a ball onto a wedge on the floor so that it bounces into an open box.

    ## Description
    A 0.0335 kg ball (radius 0.02 m) is held above the origin and dropped from rest at height
    ``drop_height`` (m). Slot 1 is the floor at the origin: a 45-degree wedge there with yaw omega
    (rad) sends a vertically falling ball along (sin omega, -cos omega) with horizontal speed
    (1+e)/2 v and vertical speed -(1-e)/2 v (m/s, v the speed at impact; frictionless bounce), e the
    ball/wedge pair restitution.

    ## Tools
    ``MultiDiscrete([19])``: slot 1 (floor at the origin) takes any catalog option; a pendulum there
    hangs at the origin and swings in its plane, a bridge stands over the origin.

    {tool_table}

    ## Action Space
    {action_space_table}

    ## Goal
    An open box (0.1 m x 0.1 m inside, walls 0.02 m high and 0.005 m thick) on the floor at
    gx ~ U(-0.45, 0.45) m, gy ~ U(-0.45, 0) m, resampled until |gx| > 0.15 m and |gy| > 0.15 m.

    {success_rule}

    ## Observation Space
    {observation_space_table}

    ``object_start`` is (0, 0, 1.9) m: the ball held above the origin at the middle of the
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
    * v0: first release.
    """

    name = "Bounce"
    summary = "Drop the ball from a chosen height onto a wedge so that it bounces into the open box."
    object = dataclasses.replace(STANDARD_BALL, mass=0.0335).at((0.0, 0.0, 0.5 * (DROP_HEIGHT.low + DROP_HEIGHT.high)))
    release = Release("drop", DROP_HEIGHT.name)
    airborne = True
    slots = (Slot("slot1", "surface", "the floor at the origin, under the dropped ball", FixedPlace((0.0, 0.0, 0.0))),)
    extra_controls = (DROP_HEIGHT,)
    goal = Goal.open_box(0.0, sampler="gx ~ U(-0.45, 0.45), gy ~ U(-0.45, 0), resampled until |gx|, |gy| > 0.15")
    reference_construction = (6,)
    camera = {"lookat": (0.0, -0.2, 0.4), "distance": 2.4, "azimuth": 200.0, "elevation": -25.0}
    workspace_camera = CameraPlacement((1.5, 1.3, 1.9), (0.0, -0.2, 0.95), fovy=58.0)

    def build_fixtures(self, scene) -> None:
        pass  # the floor and the goal box are added for every task

    def sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        while True:
            goal = np.array([rng.uniform(-GOAL_HALF_RANGE, GOAL_HALF_RANGE), rng.uniform(-GOAL_HALF_RANGE, 0.0)])
            if np.all(np.abs(goal) > GOAL_MIN_OFFSET):
                return goal
