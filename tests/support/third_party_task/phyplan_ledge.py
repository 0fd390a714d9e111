"""Ledge: strike a puck along a table so that it slides off the far end onto a goal on the floor."""
from __future__ import annotations

import numpy as np

from phyplan_envs import catalog
from phyplan_envs.catalog import Material
from phyplan_envs.task import CameraPlacement, Goal, MovingObject, Slot, Task

TABLE_TOP = 0.31
TABLE_CENTRE = (-0.1, -0.175, TABLE_TOP / 2)
TABLE_HALF_SIZE = (0.2, 0.325, TABLE_TOP / 2)  # x in [-0.3, 0.1], y in [-0.5, 0.15]: the edge at y = -0.5
PUCK_HALF_HEIGHT = 0.01


class Ledge(Task):
    """Strike a puck with a pendulum so that it slides off the end of a table onto a goal on the floor.

    ## Description
    A 1 kg puck (radius 0.02 m, height 0.02 m, friction 0.4) rests at the origin of a table whose top
    (z = 0.31 m, friction 0.2) ends 0.5 m away, at y = -0.5 m. A pendulum in slot 1 strikes the puck
    along u = (sin psi, -cos psi); it slides, decelerated by mu g (mu = 0.3, the pair's mean), leaves
    the edge and falls 0.31 m onto the floor, where a flat square is the goal: the trial ends where the
    puck first touches the floor.

    {tool_table}

    ## Action Space
    {action_space_table}

    ## Goal
    A flat red 0.1 m x 0.1 m square on the floor at gx ~ U(-0.25, 0), gy ~ U(-0.95, -0.7).

    {success_rule}

    ## Episode End
    {episode_end}
    """

    name = "Ledge"
    summary = "Strike the puck with a pendulum so that it slides off the table's end onto the goal on the floor."
    object = MovingObject("puck", 0.02, PUCK_HALF_HEIGHT, 1.0, catalog.PUCK, (0.0, 0.0, TABLE_TOP + PUCK_HALF_HEIGHT))
    airborne = False  # a trial ends when the puck rests on the table or touches the floor
    slots = (Slot("slot1", "striker", "above the puck: a pendulum mounted there strikes it"),)
    goal = Goal("marker", 0.0, sampler="gx ~ U(-0.25, 0), gy ~ U(-0.95, -0.7)")
    camera = {"lookat": (-0.1, -0.45, 0.15), "distance": 2.0, "azimuth": 180.0, "elevation": -35.0}
    workspace_camera = CameraPlacement((0.7, -0.45, 1.8), (-0.1, -0.45, 0.1))

    def build_fixtures(self, scene) -> None:
        scene.add_box("table", TABLE_CENTRE, TABLE_HALF_SIZE, Material(friction=0.2, restitution=0.5))

    def sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        return np.array([rng.uniform(-0.25, 0.0), rng.uniform(-0.95, -0.7)])
