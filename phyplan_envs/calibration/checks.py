"""Checks of a written calibration through ``phyplan_envs.contacts``, the code every scene uses:
normal and oblique impacts on several surfaces and masses, between the grid points, at rest."""
from __future__ import annotations

import dataclasses
import math
from typing import Any

import mujoco
import numpy as np

from phyplan_envs.calibration.rigs import DropRig
from phyplan_envs.calibration.settings import (BALL_MASSES, BALL_RADIUS, CONTACT_PHASES, FIT_SPEEDS,
                                               INCLINE_DEGREES, LOW_SPEED, SURFACES)
from phyplan_envs.contacts import Calibration


@dataclasses.dataclass
class RestitutionCheck:
    """Measured restitution of one target over surfaces x masses x phases."""

    target: float
    damping: float
    ranges: dict[float, tuple[float, float]]  # speed -> (min, max)
    max_error: float  # over the fit speeds, every surface, mass and phase
    oblique_max_error: float  # normal restitution on the 45-degree incline, fit speeds
    oblique_tangential_change: float  # m/s, largest
    max_penetration: float  # m, at 8 m/s


def class_options(calibration: Calibration, impact: bool) -> dict[str, Any]:
    """The physics options at the timestep the contact class is calibrated for."""
    return {**calibration.physics_options,
            "timestep": (calibration.impact if impact else calibration.standard).timestep}


def check_restitution(calibration: Calibration, target: float, impact: bool = False) -> RestitutionCheck:
    speeds = (LOW_SPEED,) + FIT_SPEEDS
    samples = {v: [] for v in speeds}
    penetration = 0.0
    pair = calibration.pair_attributes(0.0, target, 0.0, target, impact)
    options = class_options(calibration, impact)
    for surface in SURFACES:
        for mass in BALL_MASSES:
            rig = DropRig(surface, mass, options, pair)
            for v in speeds:
                impacts = [rig.impact(v, p) for p in CONTACT_PHASES]
                samples[v] += [i.restitution for i in impacts]
                if v == max(speeds):
                    penetration = max(penetration, max(i.max_penetration for i in impacts))
    ranges = {v: (min(s), max(s)) for v, s in samples.items()}
    max_error = max(abs(e - target) for v in FIT_SPEEDS for e in samples[v])
    incline = DropRig("box", BALL_MASSES[1], options, pair, INCLINE_DEGREES)
    down = np.array([0.0, 0.0, -1.0])  # dropped vertically onto the incline
    oblique = [incline.impact(v / math.cos(math.radians(INCLINE_DEGREES)), p, down)
               for v in FIT_SPEEDS for p in CONTACT_PHASES]
    contact_class = calibration.impact if impact else calibration.standard
    return RestitutionCheck(target, contact_class.damping_for_restitution(target), ranges, max_error,
                            max(abs(i.restitution - target) for i in oblique),
                            max(i.tangential_change for i in oblique), penetration)


def interpolation_error(calibration: Calibration, impact: bool = False) -> tuple[float, float]:
    """Largest error (and where) at the midpoints between grid restitutions, plane, 1 kg."""
    worst = (0.0, math.nan)
    grid = calibration.standard.restitution_grid
    for e in (0.5 * (a + b) for a, b in zip(grid, grid[1:])):
        rig = DropRig("plane", BALL_MASSES[0], class_options(calibration, impact),
                      calibration.pair_attributes(0, e, 0, e, impact))
        error = float(np.abs(rig.restitutions(FIT_SPEEDS) - e).max())
        worst = max(worst, (error, e))
    return worst


def oblique_with_friction(calibration: Calibration, friction: float, restitution: float = 0.5) -> tuple[float, float]:
    """Range of the normal restitution of 45-degree impacts on a plane with friction (condim 3)."""
    rig = DropRig("plane", BALL_MASSES[1], calibration.physics_options,
                  calibration.pair_attributes(friction, restitution, friction, restitution))
    direction = np.array([math.sqrt(0.5), 0.0, -math.sqrt(0.5)])
    values = [rig.impact(v * math.sqrt(2), p, direction).restitution for v in FIT_SPEEDS for p in CONTACT_PHASES]
    return min(values), max(values)


def resting_penetration(calibration: Calibration, mass: float, impact: bool = False) -> float:
    rig = DropRig("plane", mass, class_options(calibration, impact),
                  calibration.pair_attributes(0.0, 0.5, 0.0, 0.5, impact))
    mujoco.mj_resetData(rig.model, rig.data)
    rig.data.qpos[2] = BALL_RADIUS
    for _ in range(round(1.0 / rig.model.opt.timestep)):
        mujoco.mj_step(rig.model, rig.data)
    return BALL_RADIUS - float(rig.data.qpos[2])


