"""Slide: strike the puck so that it stops in the goal."""
from __future__ import annotations

import math

import numpy as np

from phyplan_envs import catalog
from phyplan_envs.catalog import Material
from phyplan_envs.task import STANDARD_PUCK, CameraPlacement, Goal, MaterialChoice, Slot, Task, polar_goal

TABLE_TOP = 0.31
TABLE_HALF_SIZE = (1.0, 1.0, TABLE_TOP / 2)
TABLE_CENTRE = (-0.75, -0.75, TABLE_TOP / 2)  # spans x, y in [-1.75, 0.25]


class Slide(Task):
    """Strike a puck with a pendulum so that it slides and stops inside a goal square on a table.

    ## Description
    A 1 kg puck (cylinder, radius 0.02 m, height 0.02 m, friction 0.4) rests at the origin of a
    2 m x 2 m table (top z = 0.31 m, spanning x, y in [-1.75, 0.25] m). A pendulum in slot 1 strikes
    it low, at its centre height, along u = (sin psi, -cos psi); the puck slides without tipping and
    stops after v^2 / (2 mu g) m (v in m/s, g = 9.81 m/s^2), mu = (0.4 + table friction) / 2. The
    robot also chooses the table's friction (an extra discrete choice). A puck that leaves the table
    falls to the floor.

    ## Tools
    ``MultiDiscrete([19, 6])``: slot 1 (above the puck: only pendulums act), then the table
    friction index into (0.2, 0.3, 0.4, 0.5, 0.6, 0.7).

    {tool_table}

    ## Action Space
    {action_space_table}

    ## Goal
    A flat red 0.1 m x 0.1 m square on the table at g = (-d sin a, -d cos a), a ~ U(0, pi/2) rad,
    d ~ U(0.45, 1.6) m.

    {success_rule}

    ## Observation Space
    {observation_space_table}

    ``object_start`` is the puck on the table, (0, 0, 0.32) m.
    No friction, restitution or mass: the description holds their nominal values, ``info`` the
    true ones.

    ## Rewards
    R = 1 - ||p - g|| / ||s0 - g|| on xy (m), p the outcome, s0 = (0, 0) m; unclipped.

    ## Starting State
    Puck at rest at (0, 0, 0.32) m before every trial.

    ## Episode End
    A trial ends when the puck has come to rest (planar speed < 0.01 m/s for 0.1 s after it moved),
    when it touches the floor, or after 4 s of simulated time; the outcome is the puck's (x, y) then, m.

    {episode_end}

    ## Info
    {info_table}

    ## Arguments
    {arguments_table}

    ## Version History
    * v0: first release.
    """

    name = "Slide"
    summary = "Strike the puck with a pendulum so that it slides across the table and stops in the goal."
    object = STANDARD_PUCK.at((0.0, 0.0, TABLE_TOP + STANDARD_PUCK.half_height))
    airborne = False
    slots = (Slot("slot1", "striker", "above the puck: a pendulum mounted there strikes it"),)
    material_choices = (MaterialChoice("table_friction", "table", catalog.SLIDE_TABLE_FRICTIONS,
                                       "friction of the sliding table (the puck/table pair takes the mean with 0.4)"),)
    goal = Goal("marker", TABLE_TOP, sampler="g = (-d sin a, -d cos a), a ~ U(0, pi/2), d ~ U(0.45, 1.6)")
    reference_construction = (12, 0)
    camera = {"lookat": (-0.7, -0.7, 0.3), "distance": 2.6, "azimuth": 225.0, "elevation": -45.0}
    workspace_camera = CameraPlacement((0.8, 0.8, 1.9), (-0.65, -0.65, 0.31))

    def build_fixtures(self, scene) -> None:
        nominal = Material(catalog.SLIDE_TABLE_FRICTIONS[0], 0.5)
        scene.add_box("table", TABLE_CENTRE, TABLE_HALF_SIZE, nominal)

    def sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        return polar_goal(rng, (0.0, math.pi / 2), (0.45, 1.6))
