"""Launch: hit the ball off a pillar into the box."""
from __future__ import annotations

import math

import numpy as np

from phyplan_envs import catalog
from phyplan_envs.task import STANDARD_BALL, CameraPlacement, Goal, Slot, Task, polar_goal

PILLAR_HALF_SIZE = (0.025, 0.025, 0.155)  # 0.05 x 0.05 x 0.31, top at z = 0.31
BALL_ON_PILLAR = (0.0, 0.0, 0.33)
STRIKER_SLOT = Slot("slot1", "striker", "the top of the pillar: a pendulum mounted there strikes the ball")


def add_pillar(scene) -> None:
    """The pillar of Launch and Ricochet; the ball rests on its top."""
    scene.add_box("pillar", (0.0, 0.0, PILLAR_HALF_SIZE[2]), PILLAR_HALF_SIZE, catalog.PILLAR)


class Launch(Task):
    """Hit a ball off a pillar with a pendulum so that it flies into an open box on the floor.

    ## Description
    A 1 kg ball (radius 0.02 m) rests on a 0.05 m x 0.05 m x 0.31 m pillar at the origin. The robot
    chooses the tool for slot 1, the pillar top, and its controls. A pendulum there is released from
    rest at angle ``pendulum_release`` (rad) from vertical in the swing plane ``pendulum_plane`` psi
    (rad); its bob strikes the ball at the bottom of its arc and sends it along u = (sin psi, -cos psi)
    into the third quadrant. The ball flies a parabola from z = 0.33 m. A wedge or bridge in slot 1
    cannot move the ball.

    ## Tools
    ``MultiDiscrete([19])``: slot 1 takes any catalog option (0 empty, 1-6 wedges, 7-12 pendulums,
    13-18 bridges). Only pendulums act here.

    {tool_table}

    ## Action Space
    {action_space_table}

    ## Goal
    An open box (0.1 m x 0.1 m inside, walls 0.02 m high and 0.005 m thick) on the floor at
    g = (-d sin a, -d cos a) with a ~ U(0, pi/2) rad and d ~ U(0.3, 0.6) m.

    {success_rule}

    ## Observation Space
    {observation_space_table}

    ``object_start`` is the ball on the pillar, (0, 0, 0.33) m.
    No friction, restitution or mass: the description holds their nominal values, ``info`` the
    true ones.

    ## Rewards
    R = 1 - ||p - g|| / ||s0 - g|| on xy (m), p the outcome, s0 = (0, 0) m the ball at rest; unclipped.

    ## Starting State
    Each trial starts from the same context: ball at rest at (0, 0, 0.33) m, goal fixed by ``reset``.

    ## Episode End
    A trial ends at the ball's first contact with the floor or the goal box (outcome: the ball's
    (x, y) then, m), when everything is at rest, or after 4 s of simulated time.

    {episode_end}

    ## Info
    {info_table}

    ## Arguments
    {arguments_table}

    ## Version History
    * v0: first release (MuJoCo, calibrated contacts).
    """

    name = "Launch"
    summary = "Hit the ball off a pillar with a pendulum so that it lands in an open box on the floor."
    object = STANDARD_BALL.at(BALL_ON_PILLAR)
    airborne = True
    slots = (STRIKER_SLOT,)
    goal = Goal.open_box(0.0, sampler="g = (-d sin a, -d cos a), a ~ U(0, pi/2), d ~ U(0.3, 0.6)")
    reference_construction = (12,)
    camera = {"lookat": (-0.25, -0.25, 0.15), "distance": 1.6, "azimuth": 225.0, "elevation": -30.0}
    workspace_camera = CameraPlacement((0.45, 0.45, 1.05), (-0.3, -0.3, 0.1))

    def build_fixtures(self, scene) -> None:
        add_pillar(scene)

    def sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        return polar_goal(rng, (0.0, math.pi / 2), (0.3, 0.6))
