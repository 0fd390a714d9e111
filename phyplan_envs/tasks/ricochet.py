"""Ricochet: rebound the ball off a wedge to the far side of the pillar."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from phyplan_envs import catalog
from phyplan_envs.control_layout import Control
from phyplan_envs.task import STANDARD_BALL, CameraPlacement, Goal, PolarPlace, Slot, Task, polar_goal
from phyplan_envs.tasks.launch import BALL_ON_PILLAR, STRIKER_SLOT, add_pillar

# Goal polar angles a (g = (-d sin a, -d cos a)): the whole x > 0 half-plane except the strip within
# pi/20 of the -y axis, along which a pendulum alone sends the ball (see Goal).
GOAL_ANGLES = (-math.pi, -math.pi / 20)
SLOT2_RADIUS = Control("slot2_radius", "m", 0.2, 1.0, "distance r of slot 2 from the origin, on the floor")
SLOT2_ANGLE = Control("slot2_angle", "rad", math.pi / 2, 1.5 * math.pi,
                      "polar angle alpha of slot 2: it lies at (r cos alpha, r sin alpha), x <= 0")


class Ricochet(Task):
    """Hit the ball off the pillar and rebound it off a tool on the floor onto a goal beside the pillar.

    ## Description
    The Launch scene (a 0.31 m pillar; slot 1 on the pillar top) with a fully elastic 1 kg ball
    (radius 0.02 m, restitution 1.0, Ricochet only) and slot 2 on the floor at polar
    (``slot2_radius`` r in m, ``slot2_angle`` alpha in rad) in the x <= 0 half-plane. A pendulum can
    only send the ball into the third quadrant; the goal lies on the other side of the pillar
    (x > 0), so a tool in slot 2 (a wedge: its incline or its vertical back wall) must turn the ball
    back.

    ## Tools
    ``MultiDiscrete([19, 19])``: slot 1 (pillar top), slot 2 (the floor at (r, alpha)).

    {tool_table}

    ## Action Space
    {action_space_table}

    ## Goal
    A flat red 0.1 m x 0.1 m square on the floor at g = (-d sin a, -d cos a), a ~ U(-pi, -pi/20) rad,
    d ~ U(0.3, 0.6) m: the paper's x > 0 half-plane, less the strip within pi/20 rad of the -y axis.

    {success_rule}

    * *Why the ball is elastic.* With the other tasks' ball (restitution 0.5) one rebound off a
      45-degree incline cannot bring the ball back past the pillar: the ball comes from the third
      quadrant, and reversing its motion on the incline turns most of it upward, so an idealised
      one-rebound path (any strike speed of the catalog, any incline height and facing, no pillar)
      reaches no goal with y > 0 at d >= 0.4 m with R >= 0.9. With restitution 1.0 (the value of the
      original baseline scene) the same bound is R = 1.00 over the whole half-plane
      (``benchmarks/ricochet_reachability.py``; docs/tasks.md section 5.3 has both tables). Every pair of the
      ball (0.55-1.0) lies in the calibrated restitution range.
    * *Near the -y axis a pendulum alone would do.* It sends the ball along -y at psi = 0 and lands
      it in the third quadrant, so R <= 1 - |sin a|; a <= -pi/20 rad keeps that below 0.85, and the
      wedge is necessary for every goal (tested).

    ## Observation Space
    {observation_space_table}

    ``object_start`` is the ball on the pillar, (0, 0, 0.33) m.
    No friction, restitution or mass: the description holds their nominal values, ``info`` the
    true ones.

    ## Rewards
    R = 1 - ||p - g|| / ||s0 - g|| on xy (m), p the outcome, s0 = (0, 0) m; unclipped.

    ## Starting State
    Ball at rest at (0, 0, 0.33) m before every trial.

    ## Episode End
    A trial ends at the ball's first contact with the floor, at rest, or after 4 s of simulated time;
    the outcome is the ball's (x, y) then, m.

    {episode_end}

    ## Info
    {info_table}

    ## Arguments
    {arguments_table}

    ## Version History
    * v1: the ball's restitution is 1.0 and goals cover the whole x > 0 half-plane (a ~ U(-pi,
      -pi/20)), as in the paper; the reference construction was searched again on this region.
    * v0: ball restitution 0.5; goals only in the quadrant x > 0, y < 0 (a ~ U(-5 pi/12, -pi/20)),
      which one rebound of that ball covers.
    """

    name = "Ricochet"
    version = 1
    summary = ("Hit the ball off the pillar with a pendulum and rebound it off a tool on the floor so that it "
               "lands in the goal on the other side of the pillar.")
    object = dataclasses.replace(STANDARD_BALL, material=catalog.RICOCHET_BALL).at(BALL_ON_PILLAR)
    airborne = True
    slots = (STRIKER_SLOT, Slot("slot2", "surface", "the floor at polar (slot2_radius, slot2_angle), x <= 0",
                                PolarPlace(SLOT2_RADIUS.name, SLOT2_ANGLE.name)))
    extra_controls = (SLOT2_RADIUS, SLOT2_ANGLE)
    goal = Goal("marker", 0.0, sampler="g = (-d sin a, -d cos a), a ~ U(-pi, -pi/20), d ~ U(0.3, 0.6)")
    reference_construction = (12, 6)
    camera = {"lookat": (-0.1, -0.2, 0.15), "distance": 2.2, "azimuth": 180.0, "elevation": -40.0}
    workspace_camera = CameraPlacement((-1.2, 0.4, 1.4), (0.25, -0.1, 0.05))

    def build_fixtures(self, scene) -> None:
        add_pillar(scene)

    def sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        return polar_goal(rng, GOAL_ANGLES, (0.3, 0.6))
