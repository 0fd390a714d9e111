"""Fitting the damping per restitution (a bisection on the drop rig), and the design studies that
justify the settings: stiffness and impedance, timestep, integrator and friction rows."""
from __future__ import annotations

import dataclasses
import math
from typing import Sequence

import numpy as np

from phyplan_envs.calibration.rigs import DropRig, SlideRig, slide_grid
from phyplan_envs.calibration.settings import (BALL_MASSES, BISECTION_STEPS, CHOSEN, CONTACT_PHASES,
                                               CREEP_FRICTION, CREEP_INCLINE_DEGREES, FIT_SPEEDS,
                                               RESTITUTION_GRID, SLIDE_RESTITUTIONS, STUDY_RESTITUTIONS,
                                               ContactSetting)


def log(message: str) -> None:
    print(message, flush=True)


def fit_damping(rig: DropRig, target: float, speeds: Sequence[float] = FIT_SPEEDS) -> float:
    """The damping that minimises max |e - target| over ``speeds`` x contact phases.

    Every measured restitution decreases with the damping, so the minimax damping is the one
    whose largest and smallest measured values are centred on the target: a bisection.
    """
    def centre(damping: float) -> float:
        rig.set_damping(damping)
        samples = rig.restitutions(speeds)
        return 0.5 * (samples.max() + samples.min())

    low = 0.0
    if centre(low) <= target:  # even an undamped contact loses this much: no damping at all
        return low
    # Start from twice the damping of a linear spring-damper with this restitution.
    log_e = math.log(target)
    damping_ratio = -log_e / math.hypot(math.pi, log_e)
    high = 4.0 * damping_ratio * math.sqrt(-rig.model.pair_solref[0, 0]) + 10.0
    while centre(high) > target:
        low, high = high, 2.0 * high
    for _ in range(BISECTION_STEPS):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if centre(middle) > target else (low, middle)
    return 0.5 * (low + high)


def fit_table(setting: ContactSetting, targets: Sequence[float]) -> list[float]:
    rig = DropRig("plane", BALL_MASSES[0], setting.options(), setting.pair(0.0))
    return [fit_damping(rig, e) for e in targets]


def fit_grid(setting: ContactSetting) -> tuple[list[float], list[float]]:
    """Damping and its largest fit error (plane, 1 kg) for every restitution of the grid."""
    log(f"fitting {len(RESTITUTION_GRID)} restitutions at {1000 * setting.timestep:g} ms, "
        f"stiffness {setting.stiffness:.0f}")
    rig = DropRig("plane", BALL_MASSES[0], setting.options(), setting.pair(0.0))
    dampings, fit_errors = [], []
    for target in RESTITUTION_GRID:
        dampings.append(fit_damping(rig, target))
        rig.set_damping(dampings[-1])
        fit_errors.append(float(np.abs(rig.restitutions(FIT_SPEEDS) - target).max()))
        log(f"  e = {target:.2f}: damping {dampings[-1]:8.2f}, max error {fit_errors[-1]:.3f}")
    return dampings, fit_errors


# --- design studies -------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class StudyRow:
    """One setting of a restitution study: its errors, fitted dampings and penetration."""

    label: str
    errors: tuple[float, ...]  # worst |e - target| per STUDY_RESTITUTIONS, plane, speeds x phases
    gravity_errors: tuple[float, ...]  # the part from speed alone: half the spread of the phase means
    dampings: tuple[float, ...]  # fitted, per STUDY_RESTITUTIONS
    penetration: float  # m, at 8 m/s, largest over the targets


def restitution_study(setting: ContactSetting, label: str) -> StudyRow:
    rig = DropRig("plane", BALL_MASSES[0], setting.options(), setting.pair(0.0))
    errors, gravity_errors, dampings, penetration = [], [], [], 0.0
    for target in STUDY_RESTITUTIONS:
        dampings.append(fit_damping(rig, target))
        rig.set_damping(dampings[-1])
        samples = rig.restitutions(FIT_SPEEDS)
        errors.append(float(np.abs(samples - target).max()))
        gravity_errors.append(float(np.ptp(samples.mean(axis=1)) / 2))
        penetration = max(penetration, max(rig.impact(FIT_SPEEDS[-1], p).max_penetration for p in CONTACT_PHASES))
    return StudyRow(label, tuple(errors), tuple(gravity_errors), tuple(dampings), penetration)


def integrator_study(damping: float) -> tuple[float, float]:
    """(largest |e(Euler) - e(implicitfast)| with ``damping``, largest e of the ``discrete``
    integrator without any damping), plane, 1 kg, fit speeds x phases."""
    def restitutions(integrator: str, damping: float) -> np.ndarray:
        setting = dataclasses.replace(CHOSEN, integrator=integrator)
        return DropRig("plane", BALL_MASSES[0], setting.options(), setting.pair(damping)).restitutions(FIT_SPEEDS)

    difference = float(np.abs(restitutions("Euler", damping) - restitutions("implicitfast", damping)).max())
    return difference, float(restitutions("discrete", 0.0).max())


@dataclasses.dataclass(frozen=True)
class FrictionStudyRow:
    """One setting of the friction study: its slide errors, tilt, lift and creep."""

    label: str
    max_error: float
    mean_error: float
    max_tilt: float
    max_lift: float
    creep_speed: float


def friction_study(setting: ContactSetting, label: str) -> FrictionStudyRow:
    dampings = dict(zip(SLIDE_RESTITUTIONS, fit_table(setting, SLIDE_RESTITUTIONS)))
    slides = list(slide_grid(lambda mu, e: setting.pair(dampings[e], mu), setting.options()).values())
    errors = [abs(s.distance_ratio - 1) for s in slides]
    incline = SlideRig(setting.options(), setting.pair(dampings[0.5], CREEP_FRICTION), CREEP_INCLINE_DEGREES)
    return FrictionStudyRow(label, max(errors), float(np.mean(errors)), max(s.max_tilt for s in slides),
                            max(s.max_lift for s in slides), incline.creep_speed())


