"""Fit and verify the contact calibration used by every PhyPlan scene.

    python benchmarks/calibrate_contacts.py

Writes ``phyplan_envs/data/contact_calibration.json`` (the settings and the damping-per-restitution
table that ``phyplan_envs.contacts`` loads at import) and ``docs/calibration.md`` (the published
accuracy). Both files are written atomically. Steps:

1. Fit, for every restitution of the grid, the direct-form damping whose measured restitution is
   centred on the target: a bisection on the damping that minimises the largest error over the
   fit impact speeds (1-8 m/s) and over the contact phases (where, within one timestep, the ball
   first touches the surface).
2. Reload ``phyplan_envs.contacts`` from its file and check, through its public
   ``pair_attributes``, normal impacts on a plane, a box and a convex mesh for both ball masses,
   an oblique impact on a 45-degree incline, the resting penetration and the slide distance of a
   puck for the scenes' friction coefficients.
3. Design studies that justify the settings: stiffness and impedance, timestep convergence,
   and the friction-row settings.
4. The same fit and checks for the impact class (the wedges' stiffer, finer-stepped contacts) and
   the Bounce range it gives (``benchmarks/bounce_range.py``, run in a fresh process so that it
   imports the tables just written).
"""
from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import json
import math
import subprocess
import sys
import time
from pathlib import Path
from types import ModuleType
from typing import Any, Callable, Sequence

import mujoco
import numpy as np
from dm_control import mjcf

from phyplan_envs.files import atomic_write

REPO = Path(__file__).resolve().parents[1]
JSON_PATH = REPO / "phyplan_envs" / "data" / "contact_calibration.json"
DOC_PATH = REPO / "docs" / "calibration.md"
MODULE_PATH = REPO / "phyplan_envs" / "contacts.py"
COMMAND = "python benchmarks/calibrate_contacts.py"

# --- the chosen settings (written to the JSON, read back by phyplan_envs.contacts) -------------
TIMESTEP = 0.0005
INTEGRATOR = "implicitfast"
CONE = "elliptic"
IMPRATIO = 100.0
STIFFNESS = 2.0e5
SKIN_SOLIMP = (0.02, 0.99, 0.0003, 0.5, 2.0)  # soft 0.3 mm skin, then constant impedance 0.99
FRICTION_DAMPING = 100.0
RESTITUTION_GRID = tuple(round(0.10 + 0.05 * i, 2) for i in range(19))  # 0.10 .. 1.00
# The impact class (wedges): the standard contact made IMPACT_SPEEDUP times shorter (stiffness x its
# square, skin width / it) and stepped IMPACT_SUBSTEPS times finer while it is close: the speed-up
# shortens the free-flight lag, the extra factor 4 quarters the contact-phase error of e.
IMPACT_SPEEDUP = 4.0
IMPACT_SUBSTEPS = 16

# --- the test protocol --------------------------------------------------------------------------
BALL_RADIUS = 0.02
BALL_MASSES = (1.0, 0.0335)
SURFACES = ("plane", "box", "mesh")
FIT_SPEEDS = (1.0, 2.0, 4.0, 6.0, 8.0)
LOW_SPEED = 0.5  # reported, not fitted: gravity acts during the whole contact
CONTACT_PHASES = tuple((i + 0.5) / 16 for i in range(16))
RESTITUTION_TOLERANCE = 0.05
INCLINE_DEGREES = 45.0
MAX_IMPACT_STEPS = 4000  # a ball still touching after 2 s has stopped: restitution 0
BISECTION_STEPS = 22

PUCK_RADIUS, PUCK_HALF_HEIGHT, PUCK_MASS = 0.02, 0.01, 1.0
TABLE_HALF_LENGTH = 10.0
SLIDE_FRICTIONS = tuple(round(0.10 + 0.05 * i, 2) for i in range(10))  # 0.10 .. 0.55
SLIDE_SPEEDS = (0.5, 1.0, 2.0, 3.0, 4.0)
SLIDE_RESTITUTIONS = (0.3, 0.5, 0.75)
SLIDE_TOLERANCE = 0.05
SETTLE_TIME = 0.3
CREEP_INCLINE_DEGREES, CREEP_FRICTION = 10.0, 0.3

MUJOCO_DEFAULT_SOLIMP = (0.9, 0.95, 0.001, 0.5, 2.0)
CONSTANT_SOLIMP = (0.99, 0.99, 0.001, 0.5, 2.0)
STUDY_RESTITUTIONS = (0.25, 0.5, 0.8)
STUDY_STIFFNESSES = (1.0e5, 2.0e5, 4.0e5)
STUDY_TIMESTEPS = (0.001, 0.0005, 0.00025)


def log(message: str) -> None:
    print(message, flush=True)


# --- contact settings ----------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class ContactSetting:
    """The options and pair parameters of a candidate calibration, except the fitted damping."""

    timestep: float = TIMESTEP
    integrator: str = INTEGRATOR
    impratio: float = IMPRATIO
    stiffness: float = STIFFNESS
    solimp: tuple[float, ...] = SKIN_SOLIMP
    friction_damping: float | None = FRICTION_DAMPING  # None: friction rows reuse solref (MuJoCo default)

    def options(self) -> dict[str, Any]:
        return {"timestep": self.timestep, "cone": CONE, "integrator": self.integrator, "impratio": self.impratio}

    def pair(self, damping: float, friction: float = 0.0) -> dict[str, Any]:
        """``<pair>`` attributes with normal ``damping`` and pair ``friction``."""
        attrs: dict[str, Any] = {"condim": 3 if friction > 0 else 1,
                                 "friction": (friction, friction, 0.005, 0.0001, 0.0001),
                                 "solref": (-self.stiffness, -damping), "solimp": self.solimp}
        if friction > 0 and self.friction_damping is not None:
            attrs["solreffriction"] = (-self.stiffness, -self.friction_damping)
        return attrs


CHOSEN = ContactSetting()


def impact_setting(speedup: float = IMPACT_SPEEDUP, substeps: int = IMPACT_SUBSTEPS) -> ContactSetting:
    """The standard setting ``speedup`` times faster, at the timestep / ``substeps``."""
    solimp = SKIN_SOLIMP[:2] + (SKIN_SOLIMP[2] / speedup,) + SKIN_SOLIMP[3:]
    return dataclasses.replace(CHOSEN, timestep=TIMESTEP / substeps, stiffness=STIFFNESS * speedup ** 2,
                               solimp=solimp)


IMPACT_CHOSEN = impact_setting()


# --- drop / impact rig ----------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Impact:
    """One impact of the ball, measured at the first contact-free state after the contact."""

    restitution: float  # outgoing / incoming normal speed
    tangential_change: float  # |tangential velocity - free-flight prediction|, m/s
    max_penetration: float  # m


class DropRig:
    """A free ball of radius 0.02 and one surface, joined by a single explicit contact pair."""

    def __init__(self, surface: str, ball_mass: float, options: dict[str, Any], pair: dict[str, Any],
                 incline_degrees: float = 0.0):
        root = _new_root(f"drop_{surface}", options)
        tilt = math.radians(incline_degrees)
        self.normal = np.array([math.sin(tilt), 0.0, math.cos(tilt)])  # outward normal of the struck face
        surface_geom = _add_surface(root, surface, incline_degrees, self.normal)
        ball_body = root.worldbody.add("body", name="ball", pos=[0, 0, 1])
        ball_body.add("freejoint")
        ball = ball_body.add("geom", name="ball", type="sphere", size=[BALL_RADIUS], mass=ball_mass,
                             contype=0, conaffinity=0)
        root.contact.add("pair", geom1=ball, geom2=surface_geom, **pair)
        self.physics = mjcf.Physics.from_mjcf_model(root)
        self.model, self.data = self.physics.model.ptr, self.physics.data.ptr

    def set_damping(self, damping: float) -> None:
        self.model.pair_solref[0, 1] = -damping

    def impact(self, speed: float, phase: float, direction: np.ndarray | None = None) -> Impact:
        """Start the ball just above the face, moving at ``speed`` along ``direction`` (default: the
        inward normal), so that it reaches the surface ``phase`` of a timestep after the start.
        A ball that never leaves the surface again has restitution 0."""
        model, data, normal = self.model, self.data, self.normal
        direction = -normal if direction is None else direction
        mujoco.mj_resetData(model, data)
        velocity = speed * direction
        approach_speed = -float(velocity @ normal)
        data.qpos[:3] = normal * (BALL_RADIUS + phase * approach_speed * model.opt.timestep)
        data.qvel[:3] = velocity
        gravity_tangential = _tangential(model.opt.gravity, normal)
        incoming = None
        incoming_time = 0.0
        penetration = 0.0
        for _ in range(MAX_IMPACT_STEPS):
            state_velocity, state_time = data.qvel[:3].copy(), data.time
            mujoco.mj_step(model, data)  # data.contact now describes the state before this step
            if data.ncon:
                if incoming is None:
                    incoming, incoming_time = state_velocity, state_time
                penetration = max(penetration, -float(data.contact.dist[:data.ncon].min()))
            elif incoming is not None:
                restitution = float(state_velocity @ normal) / -float(incoming @ normal)
                predicted = _tangential(incoming, normal) + gravity_tangential * (state_time - incoming_time)
                change = float(np.linalg.norm(_tangential(state_velocity, normal) - predicted))
                return Impact(restitution, change, penetration)
        return Impact(0.0, math.nan, penetration)

    def restitutions(self, speeds: Sequence[float], phases: Sequence[float] = CONTACT_PHASES) -> np.ndarray:
        """Measured restitution, one row per speed, one column per contact phase."""
        return np.array([[self.impact(v, p).restitution for p in phases] for v in speeds])


def _new_root(name: str, options: dict[str, Any]) -> mjcf.RootElement:
    root = mjcf.RootElement(model=name)
    for key, value in options.items():
        setattr(root.option, key, value)
    return root


def _add_surface(root: mjcf.RootElement, surface: str, incline_degrees: float, normal: np.ndarray) -> mjcf.Element:
    """A fixed surface whose struck face passes through the origin with outward ``normal``."""
    euler = [0, incline_degrees, 0]
    common = {"name": "surface", "contype": 0, "conaffinity": 0}
    if surface == "plane":
        return root.worldbody.add("geom", type="plane", size=[2, 2, 0.1], euler=euler, **common)
    if surface == "box":
        return root.worldbody.add("geom", type="box", size=[0.5, 0.5, 0.05], pos=list(-0.05 * normal),
                                  euler=euler, **common)
    if surface == "mesh":  # a convex octagonal prism, top face at z = 0
        angles = np.arange(8) * (2 * math.pi / 8)
        vertices = [(0.3 * math.cos(a), 0.3 * math.sin(a), z) for z in (-0.1, 0.0) for a in angles]
        root.asset.add("mesh", name="prism", vertex=np.ravel(vertices).tolist())
        return root.worldbody.add("geom", type="mesh", mesh="prism", euler=euler, **common)
    raise ValueError(f"unknown surface {surface!r}")


def _tangential(vector: np.ndarray, normal: np.ndarray) -> np.ndarray:
    return vector - (vector @ normal) * normal


# --- fitting ----------------------------------------------------------------------------------------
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


# --- sliding puck ---------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Slide:
    """The outcome of one slide of the puck, started at ``speed`` on the table."""

    distance_ratio: float  # measured distance / (v^2 / (2 mu g))
    max_tilt: float  # rad, of the puck's axis from the vertical
    max_lift: float  # m, of the puck above its resting height
    final_speed: float  # m/s, at the end of the run (1.3 x the ideal stopping time + 0.2 s)


class SlideRig:
    """A puck (cylinder r = 0.02, half height 0.01, 1 kg) on a long box table, or on an incline."""

    def __init__(self, options: dict[str, Any], pair: dict[str, Any], incline_degrees: float = 0.0):
        root = _new_root("slide", options)
        tilt = math.radians(incline_degrees)
        normal = np.array([math.sin(tilt), 0.0, math.cos(tilt)])
        table = root.worldbody.add("geom", name="table", type="box", size=[TABLE_HALF_LENGTH, 0.5, 0.05],
                                   pos=list(-0.05 * normal), euler=[0, incline_degrees, 0], contype=0, conaffinity=0)
        start = -(TABLE_HALF_LENGTH - 0.5) * np.array([math.cos(tilt), 0.0, -math.sin(tilt)])
        body = root.worldbody.add("body", name="puck", pos=list(start + PUCK_HALF_HEIGHT * normal),
                                  euler=[0, incline_degrees, 0])
        body.add("freejoint")
        puck = body.add("geom", name="puck", type="cylinder", size=[PUCK_RADIUS, PUCK_HALF_HEIGHT],
                        mass=PUCK_MASS, contype=0, conaffinity=0)
        root.contact.add("pair", geom1=puck, geom2=table, **pair)
        self.physics = mjcf.Physics.from_mjcf_model(root)
        self.model, self.data = self.physics.model.ptr, self.physics.data.ptr

    def settle(self) -> None:
        mujoco.mj_resetData(self.model, self.data)
        for _ in range(round(SETTLE_TIME / self.model.opt.timestep)):
            mujoco.mj_step(self.model, self.data)

    def slide(self, speed: float) -> Slide:
        model, data = self.model, self.data
        friction = float(model.pair_friction[0, 0])
        gravity = float(np.linalg.norm(model.opt.gravity))
        ideal = speed ** 2 / (2 * friction * gravity)
        self.settle()
        start_x, rest_z = float(data.qpos[0]), float(data.qpos[2])
        data.qvel[0] = speed
        max_tilt = max_lift = 0.0
        for _ in range(round((1.3 * speed / (friction * gravity) + 0.2) / model.opt.timestep)):
            mujoco.mj_step(model, data)
            qx, qy = float(data.qpos[4]), float(data.qpos[5])
            max_tilt = max(max_tilt, math.acos(max(-1.0, 1.0 - 2.0 * (qx * qx + qy * qy))))
            max_lift = max(max_lift, float(data.qpos[2]) - rest_z)
        return Slide((float(data.qpos[0]) - start_x) / ideal, max_tilt, max_lift,
                     float(np.linalg.norm(data.qvel[:3])))

    def creep_speed(self, duration: float = 1.0) -> float:
        """Mean speed (m/s) of a puck left at rest on an incline inside its friction cone."""
        self.settle()
        start = self.data.qpos[:3].copy()
        for _ in range(round(duration / self.model.opt.timestep)):
            mujoco.mj_step(self.model, self.data)
        return float(np.linalg.norm(self.data.qpos[:3] - start)) / duration


def slide_grid(pair_for: Callable[[float, float], dict[str, Any]], options: dict[str, Any],
               restitutions: Sequence[float] = SLIDE_RESTITUTIONS,
               frictions: Sequence[float] = SLIDE_FRICTIONS) -> dict[tuple[float, float, float], Slide]:
    """Slides for every (pair restitution, friction, speed); ``pair_for(friction, restitution)``."""
    results = {}
    for restitution in restitutions:
        for friction in frictions:
            rig = SlideRig(options, pair_for(friction, restitution))
            for speed in SLIDE_SPEEDS:
                results[(restitution, friction, speed)] = rig.slide(speed)
    return results


def load_contacts_module() -> ModuleType:
    """``phyplan_envs/contacts.py`` loaded from its file (it reads the JSON just written), without
    importing the rest of the package."""
    spec = importlib.util.spec_from_file_location("calibrated_contacts", MODULE_PATH)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up while the class is created
    spec.loader.exec_module(module)
    return module


# --- verification -------------------------------------------------------------------------------------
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


def class_options(contacts: ModuleType, impact: bool) -> dict[str, Any]:
    """``PHYSICS_OPTIONS`` at the timestep the contact class is calibrated for."""
    return {**contacts.PHYSICS_OPTIONS, "timestep": (contacts.IMPACT if impact else contacts.STANDARD).timestep}


def check_restitution(contacts: ModuleType, target: float, impact: bool = False) -> RestitutionCheck:
    speeds = (LOW_SPEED,) + FIT_SPEEDS
    samples = {v: [] for v in speeds}
    penetration = 0.0
    pair = contacts.pair_attributes(0.0, target, 0.0, target, impact)
    options = class_options(contacts, impact)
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
    contact_class = contacts.IMPACT if impact else contacts.STANDARD
    return RestitutionCheck(target, contact_class.damping_for_restitution(target), ranges, max_error,
                            max(abs(i.restitution - target) for i in oblique),
                            max(i.tangential_change for i in oblique), penetration)


def interpolation_error(contacts: ModuleType, impact: bool = False) -> tuple[float, float]:
    """Largest error (and where) at the midpoints between grid restitutions, plane, 1 kg."""
    worst = (0.0, math.nan)
    grid = contacts.RESTITUTION_GRID
    for e in (0.5 * (a + b) for a, b in zip(grid, grid[1:])):
        rig = DropRig("plane", BALL_MASSES[0], class_options(contacts, impact),
                      contacts.pair_attributes(0, e, 0, e, impact))
        error = float(np.abs(rig.restitutions(FIT_SPEEDS) - e).max())
        worst = max(worst, (error, e))
    return worst


def oblique_with_friction(contacts: ModuleType, friction: float, restitution: float = 0.5) -> tuple[float, float]:
    """Range of the normal restitution of 45-degree impacts on a plane with friction (condim 3)."""
    rig = DropRig("plane", BALL_MASSES[1], contacts.PHYSICS_OPTIONS,
                  contacts.pair_attributes(friction, restitution, friction, restitution))
    direction = np.array([math.sqrt(0.5), 0.0, -math.sqrt(0.5)])
    values = [rig.impact(v * math.sqrt(2), p, direction).restitution for v in FIT_SPEEDS for p in CONTACT_PHASES]
    return min(values), max(values)


def resting_penetration(contacts: ModuleType, mass: float, impact: bool = False) -> float:
    rig = DropRig("plane", mass, class_options(contacts, impact), contacts.pair_attributes(0.0, 0.5, 0.0, 0.5, impact))
    mujoco.mj_resetData(rig.model, rig.data)
    rig.data.qpos[2] = BALL_RADIUS
    for _ in range(round(1.0 / rig.model.opt.timestep)):
        mujoco.mj_step(rig.model, rig.data)
    return BALL_RADIUS - float(rig.data.qpos[2])


# --- design studies -------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class StudyRow:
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


# --- report -----------------------------------------------------------------------------------------------
def calibration_json(dampings: Sequence[float], fit_errors: Sequence[float], impact_dampings: Sequence[float],
                     impact_fit_errors: Sequence[float]) -> str:
    table = {
        "description": "Contact calibration of phyplan_envs.contacts: direct-form solref damping per pair "
                       "restitution (interpolate linearly), fitted for the settings below.",
        "generated_by": COMMAND,
        "mujoco_version": mujoco.__version__,
        "timestep": TIMESTEP,
        "integrator": INTEGRATOR,
        "cone": CONE,
        "impratio": IMPRATIO,
        "stiffness": STIFFNESS,
        "solimp": list(SKIN_SOLIMP),
        "friction_damping": FRICTION_DAMPING,
        "fit": {"speeds": list(FIT_SPEEDS), "contact_phases": len(CONTACT_PHASES),
                "criterion": "minimise max |measured - target| over speeds x phases (plane, 1 kg ball)"},
        "restitution": list(RESTITUTION_GRID),
        "damping": [round(b, 3) for b in dampings],
        "fit_max_error": [round(e, 4) for e in fit_errors],
        "impact": {
            "description": "The impact class (wedge pairs): its own stiffness and skin, stepped 'substeps' "
                           "times finer than 'timestep' while such a contact is close; damping fitted at that "
                           "finer timestep.",
            "stiffness": IMPACT_CHOSEN.stiffness,
            "solimp": list(IMPACT_CHOSEN.solimp),
            "substeps": IMPACT_SUBSTEPS,
            "restitution": list(RESTITUTION_GRID),
            "damping": [round(b, 3) for b in impact_dampings],
            "fit_max_error": [round(e, 4) for e in impact_fit_errors],
        },
    }
    return json.dumps(table, indent=1) + "\n"


def _pct(ratio: float) -> str:
    return f"{100 * (ratio - 1):+.1f}"


def restitution_table(checks: list[RestitutionCheck]) -> list[str]:
    lines = ["| target e | damping | " + " | ".join(f"{v:g} m/s" for v in (LOW_SPEED,) + FIT_SPEEDS)
             + " | max err | incline err | incline dv_t (m/s) | pen. (mm) |",
             "|" + "---|" * (2 + len(FIT_SPEEDS) + 1 + 4)]
    for c in checks:
        cells = [f"{c.ranges[v][0]:.3f}-{c.ranges[v][1]:.3f}" for v in (LOW_SPEED,) + FIT_SPEEDS]
        lines.append(f"| {c.target:.2f} | {c.damping:.1f} | " + " | ".join(cells)
                     + f" | {c.max_error:.3f} | {c.oblique_max_error:.3f} | {c.oblique_tangential_change:.4f} "
                       f"| {1000 * c.max_penetration:.1f} |")
    return lines


def study_table(rows: list[StudyRow]) -> list[str]:
    header = " | ".join(f"e = {e:g}" for e in STUDY_RESTITUTIONS)
    lines = [f"| setting | {header} | fitted damping ({' / '.join(f'{e:g}' for e in STUDY_RESTITUTIONS)}) "
             "| pen. at 8 m/s (mm) |", "|---|" + "---|" * (len(STUDY_RESTITUTIONS) + 2)]
    for r in rows:
        cells = " | ".join(f"{e:.3f} ({g:.3f})" for e, g in zip(r.errors, r.gravity_errors))
        dampings = " / ".join(f"{b:.0f}" for b in r.dampings)
        lines.append(f"| {r.label} | {cells} | {dampings} | {1000 * r.penetration:.1f} |")
    return lines


@dataclasses.dataclass
class ImpactReport:
    """What the impact class's section shows."""

    checks: list[RestitutionCheck]
    interpolation: tuple[float, float]
    rest: dict[float, float]
    slides: dict[tuple[float, float, float], Slide]
    study: list[StudyRow]
    bounce: str  # benchmarks/bounce_range.py's output


def impact_markdown(report: ImpactReport) -> list[str]:
    worst = max(report.checks, key=lambda c: c.max_error)
    scene_checks = [c for c in report.checks if 0.25 <= c.target <= 0.8]
    half = next(c for c in report.checks if c.target == 0.5)
    slides = list(report.slides.values())
    lines = [
        "",
        "## Impact contacts (wedges)",
        "",
        "Every pair of a wedge (incline and base plate) uses the impact class, `contacts.IMPACT` "
        "(`pair_attributes(..., impact=True)`); the scene steps "
        f"{IMPACT_SUBSTEPS} times finer ({1e6 * IMPACT_CHOSEN.timestep:g} us) while the object is within "
        "reach of such a geom (`phyplan_envs.physics`), and the class is calibrated at that timestep.",
        "",
        "Why: with the standard class a contact lasts about 7 ms. During it the ball keeps its tangential "
        "velocity but not the normal one, so free flight starts where the rigid bounce would have been "
        "(e x normal speed x 7 ms) earlier along the normal: up to 1.7 cm back and 1.9 cm low at the highest "
        "Bounce drop. The flight after a 45-degree bounce descends steeply, so the landing range fell 4-13 % "
        "short of the rigid-impact prediction, growing with the drop height (table below). On top of the lag, "
        "the range after a fast bounce changes by about 2 / (1 - e^2) times the relative error of e, so the "
        "standard class's contact-phase scatter of e (+-0.03) alone moves it by several percent.",
        "",
        f"* Stiffness {IMPACT_CHOSEN.stiffness:.0f} ({IMPACT_SPEEDUP:g}^2 x {STIFFNESS:.0f}) and skin width "
        f"{1000 * IMPACT_CHOSEN.solimp[2]:g} mm (0.3 mm / {IMPACT_SPEEDUP:g}): the standard contact made "
        f"{IMPACT_SPEEDUP:g} times shorter, so the lag is {IMPACT_SPEEDUP:g} times smaller.",
        f"* Timestep / {IMPACT_SUBSTEPS}: {IMPACT_SPEEDUP:g} keeps as many steps per contact as the standard "
        "class has; the further factor 4 quarters the contact-phase error of e (first order in the step).",
        "* Cost: a Bounce trial of 700-1800 scene steps takes 150-300 more MuJoCo steps (the fine steps from "
        "just before the contact to its end, about 2 ms, and while the ball passes low over the base plate); "
        "no other contact is stepped finer.",
        f"* The skin, the friction damping ({FRICTION_DAMPING:g}) and impratio are the standard class's: a "
        "puck's pair with a wedge has friction 0.2 (0.4 and 0), checked below.",
        "",
        "Restitution of the impact class (same protocol, phases spread over its own timestep):",
        "",
        *restitution_table(report.checks),
        "",
        f"* Largest error over 1-8 m/s: {worst.max_error:.3f} (target {worst.target:.2f}); over the scene range "
        f"0.25-0.80: {max(c.max_error for c in scene_checks):.3f}; penetration at 8 m/s "
        f"{1000 * half.max_penetration:.1f} mm at e = 0.5.",
        f"* Between grid points: largest error {report.interpolation[0]:.3f} (e = {report.interpolation[1]:.3f}).",
        f"* Resting penetration: {', '.join(f'{1000 * d:.3f} mm ({m:g} kg ball)' for m, d in report.rest.items())}.",
        f"* Puck slides at pair friction 0.2 (pair restitutions {', '.join(f'{e:g}' for e in SLIDE_RESTITUTIONS)}, "
        f"v = {', '.join(f'{v:g}' for v in SLIDE_SPEEDS)} m/s): largest distance error "
        f"{100 * max(abs(x.distance_ratio - 1) for x in slides):.1f} %, largest tilt "
        f"{math.degrees(max(x.max_tilt for x in slides)):.1f} degrees, largest lift "
        f"{1000 * max(x.max_lift for x in slides):.2f} mm.",
        "",
        "Candidates (worst |e - target| as in the stiffness study below; in brackets the speed-only part):",
        "",
        *study_table(report.study),
        "",
        "The restitution alone does not choose between them: the lag does. While choosing, the env's wedge "
        "pairs re-parametrised with each candidate (31 drop heights, 3 yaws) gave a largest range error of "
        "about 6 % (speed-up 2), 4 % (speed-up 4, 8 substeps) and 3-4 % (the chosen one; table below); the "
        "lag shrinks with the speed-up, and the substeps cut the phase scatter of e, which the range magnifies "
        "(x 2 / (1 - e^2)).",
        "",
        "### Bounce range",
        "",
        "`python benchmarks/bounce_range.py`: the simulated range against the rigid-impact prediction "
        "from the exact first-contact height (see the script's docstring), `standard` = the wedge pairs "
        "with the standard class and no substeps (the contacts before the impact class), `impact` = as "
        "shipped. Tolerance 5 %.",
        "",
        report.bounce.strip(),
    ]
    return lines


def calibration_markdown(checks: list[RestitutionCheck], interpolation: tuple[float, float],
                         friction_oblique: dict[float, tuple[float, float]], rest: dict[float, float],
                         puck_rest: float, slides: dict[tuple[float, float, float], Slide],
                         study: list[StudyRow], timestep_study: list[StudyRow], integrators: tuple[float, float],
                         friction_rows: list[FrictionStudyRow], impact: ImpactReport, runtime: float) -> str:
    worst = max(checks, key=lambda c: c.max_error)
    scene_checks = [c for c in checks if 0.25 <= c.target <= 0.8]
    half = next(c for c in checks if c.target == 0.5)
    normal_low = min(half.ranges[v][0] for v in FIT_SPEEDS)
    normal_high = max(half.ranges[v][1] for v in FIT_SPEEDS)
    phase_half_band = max(0.5 * (c.ranges[v][1] - c.ranges[v][0]) for c in checks for v in FIT_SPEEDS)
    slow_misses = [c.target for c in checks
                   if max(abs(e - c.target) for e in c.ranges[LOW_SPEED]) > RESTITUTION_TOLERANCE]
    oblique_text = " and ".join(f"{low:.3f}-{high:.3f} (pair friction {mu:g})"
                                for mu, (low, high) in friction_oblique.items())
    lines = [
        "# Contact calibration",
        "",
        f"Generated by `{COMMAND}` (MuJoCo {mujoco.__version__}, {runtime:.0f} s). The fitted table is "
        "`phyplan_envs/data/contact_calibration.json`; `phyplan_envs.contacts.pair_attributes` turns it into "
        "the attributes of every `<pair>`.",
        "",
        "## Settings",
        "",
        f"* `PHYSICS_OPTIONS`: timestep {1000 * TIMESTEP:g} ms, integrator `{INTEGRATOR}`, cone `{CONE}`, "
        f"impratio {IMPRATIO:g}.",
        f"* Normal direction: direct-form `solref = (-{STIFFNESS:.0f}, -damping(e))`, damping fitted per "
        f"restitution e on the grid {RESTITUTION_GRID[0]:.2f}..{RESTITUTION_GRID[-1]:.2f} (step 0.05) and "
        "interpolated linearly; a pair restitution outside that range raises `ValueError`.",
        f"* `solimp = {SKIN_SOLIMP}`: the impedance rises from {SKIN_SOLIMP[0]} at the surface to "
        f"{SKIN_SOLIMP[1]} within the first {1000 * SKIN_SOLIMP[2]:g} mm of penetration (a thin soft skin) and "
        "is constant below it, over nearly all of an impact's penetration. A fully constant impedance would "
        "meet the restitution tolerance too (see the stiffness study); the skin is there for sliding contacts "
        "(see Friction) and happens to lower the restitution error as well.",
        f"* Friction: pair friction = mean of the materials', elliptic cone, condim 3 (condim 1 when it is 0), "
        f"`solreffriction = (-{STIFFNESS:.0f}, -{FRICTION_DAMPING:g})` for every friction coefficient.",
        f"* Wedge pairs use a second, stiffer class stepped {IMPACT_SUBSTEPS} times finer while close: see "
        "Impact contacts (wedges) at the end; everything above it is about the standard class.",
        "* No contact margin or gap: in MuJoCo a margin only moves the surface outwards (the constraint "
        "acts on distance - margin), so it cannot change when a contact is first seen relative to the "
        "surface, and a gap only hides contacts from the solver.",
        "",
        "## Method",
        "",
        "Restitution is measured as in a drop test: the ball (sphere r = 0.02 m) starts just above the "
        "surface with the prescribed velocity, and e = (outgoing normal velocity) / (incoming normal "
        "velocity), both taken from the simulation states: the incoming one at the first state in contact, "
        "the outgoing one at the first state without contact after it. How far above the surface the ball "
        "starts decides where, within a timestep, it first touches (the *contact phase*). The phase changes "
        f"the measured e by up to +-{phase_half_band:.3f} at {1000 * TIMESTEP:g} ms, far more than the impact "
        "speed does, and a scene meets every phase, so each measurement below covers "
        f"{len(CONTACT_PHASES)} phases evenly spread over one timestep (start heights 0 .. v dt above the "
        "surface).",
        "",
        "The damping per grid restitution is the one that minimises the largest |measured e - target| over "
        f"the impact speeds {', '.join(f'{v:g}' for v in FIT_SPEEDS)} m/s and all phases (plane, 1 kg ball). "
        "Every measurement decreases with the damping, so that damping is found by bisection on the centre "
        "of the measured range. With the direct form the constraint dynamics are a mass-independent "
        "spring-damper in acceleration units, so the same table holds for both ball masses and every "
        "geometry: the check below repeats the measurement on a plane, a box and a convex mesh for balls "
        f"of {' and '.join(f'{m:g}' for m in BALL_MASSES)} kg, through `pair_attributes`.",
        "",
        "## Restitution",
        "",
        "Measured e (min-max over 3 surfaces x 2 masses x phases) per impact speed. 'max err' is over "
        f"1-8 m/s; 0.5 m/s is shown for information (not fitted). 'incline' is the {INCLINE_DEGREES:g}-degree "
        "frictionless incline hit by a vertical fall: largest error of the normal velocity ratio and largest "
        "change of the tangential velocity beyond the free-flight (gravity) prediction. 'pen.' is the "
        "deepest penetration at 8 m/s.",
        "",
        *restitution_table(checks),
    ]
    lines += [
        "",
        f"* Largest error over 1-8 m/s: {worst.max_error:.3f} (target {worst.target:.2f}); over the scene range "
        f"0.25-0.80: {max(c.max_error for c in scene_checks):.3f}. Tolerance: {RESTITUTION_TOLERANCE}.",
        f"* Between grid points (linear interpolation, plane, 1 kg): largest error {interpolation[0]:.3f} "
        f"(e = {interpolation[1]:.3f}).",
        "* 0.5 m/s lies outside the calibrated 1-8 m/s: gravity acts during a larger part of the contact. "
        f"There the error exceeds the tolerance for e = {', '.join(f'{e:.2f}' for e in slow_misses) or 'none'}"
        " (0.000: the ball does not come off the surface).",
        "* The deep penetration at high speed is the price of a stiffness that keeps the contact long "
        "enough (about 15 timesteps) for the phase error to stay small; see the stiffness study.",
        f"* With friction (condim 3, target 0.5), balls dropped at 45 degrees onto a plane (they start to "
        f"spin) give a normal ratio of {oblique_text} over 1-8 m/s, the same as normal impacts "
        f"({normal_low:.3f}-{normal_high:.3f}).",
        f"* Resting penetration (plane, e = 0.5): {', '.join(f'{1000 * d:.3f} mm ({m:g} kg ball)' for m, d in rest.items())}"
        f"; puck on the table: {1000 * puck_rest:.3f} mm.",
    ]
    lines += [
        "",
        "## Friction",
        "",
        f"A puck (cylinder r = {PUCK_RADIUS}, half height {PUCK_HALF_HEIGHT}, {PUCK_MASS:g} kg) rests on a box "
        "table and is given a horizontal speed v; the table shows distance / (v^2 / (2 mu g)) - 1 in percent "
        f"(g = 9.81), pair restitution 0.5. Tolerance {100 * SLIDE_TOLERANCE:g} %.",
        "",
        "| pair friction | " + " | ".join(f"v = {v:g}" for v in SLIDE_SPEEDS) + " | max tilt (deg) | max lift (mm) |",
        "|" + "---|" * (len(SLIDE_SPEEDS) + 3),
    ]
    for friction in SLIDE_FRICTIONS:
        row = [slides[(0.5, friction, v)] for v in SLIDE_SPEEDS]
        lines.append(f"| {friction:.2f} | " + " | ".join(_pct(s.distance_ratio) for s in row)
                     + f" | {math.degrees(max(s.max_tilt for s in row)):.1f} | {1000 * max(s.max_lift for s in row):.2f} |")
    all_slides = list(slides.values())
    lines += [
        "",
        f"Over pair restitutions {', '.join(f'{e:g}' for e in SLIDE_RESTITUTIONS)} ({len(all_slides)} slides): "
        f"largest distance error {100 * max(abs(s.distance_ratio - 1) for s in all_slides):.1f} %, largest tilt "
        f"{math.degrees(max(s.max_tilt for s in all_slides)):.1f} degrees (no puck tips over), largest lift "
        f"{1000 * max(s.max_lift for s in all_slides):.2f} mm, largest speed left at the end "
        f"{max(s.final_speed for s in all_slides):.4f} m/s.",
        "",
        "MuJoCo's soft elliptic cone couples the normal and the friction rows: while a contact slides, the "
        "solver raises the normal force by roughly mu x (friction damping) x (sliding speed). With the "
        "friction rows sharing the normal damping (MuJoCo's default; 70-900 here, depending on the "
        "restitution) a puck launched at 4 m/s hops off the table by millimetres and rocks; the distance stays "
        "close on average but single slides are off by a few percent (first row of the comparison below). "
        "Three choices keep the hop small while Coulomb's law holds:",
        "",
        f"* a separate, smaller friction damping (`solreffriction`, {FRICTION_DAMPING:g}), the same for every "
        "friction coefficient (so a scene may change `pair_friction` at run time); below a sliding speed of "
        "about mu g / damping the friction is viscous, which adds about mu g / (2 damping^2) to the distance "
        "(under 1 % at 0.5 m/s);",
        "* the soft skin of `solimp`: near the surface the normal impedance is small, which makes the "
        "solver's normal rows much softer than its friction rows there, so the extra normal force the cone "
        "asks for is largely absorbed instead of lifting the puck;",
        f"* impratio {IMPRATIO:g}: the friction rows use the impedance at the surface ({SKIN_SOLIMP[0]}), which "
        "alone would make static friction creep; impratio hardens them again (creep on an incline below).",
        "",
        f"Friction settings compared (all {len(all_slides)} slides each; creep = mean speed of a puck left on a "
        f"{CREEP_INCLINE_DEGREES:g}-degree incline with pair friction {CREEP_FRICTION}, inside the cone):",
        "",
        "| setting | max err | mean err | max tilt (deg) | max lift (mm) | creep (mm/s) |",
        "|---|---|---|---|---|---|",
    ]
    for r in friction_rows:
        lines.append(f"| {r.label} | {100 * r.max_error:.1f} % | {100 * r.mean_error:.2f} % | "
                     f"{math.degrees(r.max_tilt):.1f} | {1000 * r.max_lift:.2f} | {1000 * r.creep_speed:.3f} |")
    lines += [
        "",
        "## Stiffness, impedance and timestep",
        "",
        "Worst |measured e - target| over 1-8 m/s and all contact phases (plane, 1 kg), each setting with its "
        "own fitted damping; in brackets the part that the impact speed alone explains (half the spread of "
        "the per-speed means over the phases; mostly gravity, which acts during the contact). Penetration is "
        "the deepest at 8 m/s.",
        "",
        *study_table(study + timestep_study),
    ]
    lines += [
        "",
        "Reading the table:",
        "",
        "* The error is dominated by the contact phase, a discretisation error: the contact starts and ends "
        "between two steps, but the spring-damper acts over whole steps. It grows with sqrt(stiffness) x "
        "timestep (the fraction of the contact that one step represents) and with the damping (low e). "
        "The speed-only part (gravity during the contact) shrinks with the stiffness instead (constant "
        "impedance rows).",
        "* The soft skin lowers the error further, presumably because the spring-damper is weak in the first "
        "fraction of a millimetre, so the partial first and last steps of the contact weigh less.",
        "* Timestep convergence: with the stiffness fixed, halving the timestep roughly halves the phase "
        "error (first order, as expected of the semi-implicit Euler step), and the fitted damping changes "
        "little, so the calibration approximates a well-defined continuous contact. 0.5 ms already meets the "
        "+-0.05 tolerance with a margin, so the scenes keep 0.5 ms; 0.25 ms would halve the error at twice "
        "the cost.",
        "* Integrator: Euler and implicitfast give the same contacts (largest difference in e "
        f"{integrators[0]:.1e} at e = 0.5): MuJoCo applies constraint forces explicitly in both, and "
        "implicitfast only treats joint damping implicitly, which helps the scenes' hinges. MuJoCo's new "
        f"`discrete` integrator, implicit in the constraints, damps the contact numerically: without any "
        f"damping it reaches only e = {integrators[1]:.3f}, so it cannot be calibrated over the grid.",
        f"* Stiffness {STIFFNESS:.0f}: lower stiffness lowers the error slightly but lets an 8 m/s ball sink "
        f"deeper (already {1000 * half.max_penetration:.0f} mm at e = 0.5 and "
        f"{1000 * checks[-1].max_penetration:.0f} mm at e = {checks[-1].target:g}, for a 20 mm radius); higher "
        "stiffness costs accuracy at this timestep (the impact class pays for its stiffness with substeps).",
    ]
    lines += impact_markdown(impact)
    return "\n".join(lines) + "\n"


def check_impact_class(contacts: ModuleType) -> ImpactReport:
    """The impact class's checks and study, and the Bounce range (a fresh process: new tables)."""
    log("impact class: checking restitution through pair_attributes(..., impact=True)")
    checks = []
    for target in RESTITUTION_GRID:
        checks.append(check_restitution(contacts, target, impact=True))
        c = checks[-1]
        log(f"  e = {target:.2f}: max error {c.max_error:.3f}, incline {c.oblique_max_error:.3f}, "
            f"penetration at 8 m/s {1000 * c.max_penetration:.1f} mm")
    interpolation = interpolation_error(contacts, impact=True)
    rest = {m: resting_penetration(contacts, m, impact=True) for m in BALL_MASSES}
    slides = slide_grid(lambda mu, e: contacts.pair_attributes(mu, e, mu, e, True), class_options(contacts, True),
                        frictions=(0.2,))
    log(f"  between grid points {interpolation[0]:.3f}; slides at mu 0.2: largest error "
        f"{100 * max(abs(x.distance_ratio - 1) for x in slides.values()):.1f} %")
    study = []
    for speedup, substeps in ((2.0, 8), (IMPACT_SPEEDUP, 8), (IMPACT_SPEEDUP, IMPACT_SUBSTEPS)):
        setting = impact_setting(speedup, substeps)
        study.append(restitution_study(setting, f"skin / {speedup:g}, k = {setting.stiffness:.0f}, "
                                                f"{1e6 * setting.timestep:g} us"))
        log(f"  {study[-1].label}: " + " ".join(f"{e:.3f}" for e in study[-1].errors))
    log("impact class: Bounce range (benchmarks/bounce_range.py)")
    bounce = subprocess.run([sys.executable, str(REPO / "benchmarks" / "bounce_range.py")], check=True,
                            capture_output=True, text=True).stdout
    log(bounce)
    return ImpactReport(checks, interpolation, rest, slides, study, bounce)


def main() -> None:
    argparse.ArgumentParser(description=__doc__.split("\n\n")[0]).parse_args()
    started = time.time()

    dampings, fit_errors = fit_grid(CHOSEN)
    impact_dampings, impact_fit_errors = fit_grid(IMPACT_CHOSEN)
    atomic_write(JSON_PATH, calibration_json(dampings, fit_errors, impact_dampings, impact_fit_errors))
    log(f"wrote {JSON_PATH.relative_to(REPO)}")

    contacts = load_contacts_module()
    log("checking restitution through pair_attributes (plane, box, mesh; both masses; incline)")
    checks = []
    for target in RESTITUTION_GRID:
        checks.append(check_restitution(contacts, target))
        c = checks[-1]
        log(f"  e = {target:.2f}: max error {c.max_error:.3f}, incline {c.oblique_max_error:.3f} "
            f"(dv_t {c.oblique_tangential_change:.4f} m/s), penetration at 8 m/s {1000 * c.max_penetration:.1f} mm")
    interpolation = interpolation_error(contacts)
    log(f"  between grid points: max error {interpolation[0]:.3f} at e = {interpolation[1]:.3f}")
    friction_oblique = {mu: oblique_with_friction(contacts, mu) for mu in (0.25, 0.45)}
    rest = {m: resting_penetration(contacts, m) for m in BALL_MASSES}
    log("  resting penetration: " + ", ".join(f"{1000 * d:.3f} mm ({m:g} kg)" for m, d in rest.items()))

    log("checking friction through pair_attributes (puck slides)")
    slides = slide_grid(lambda mu, e: contacts.pair_attributes(mu, e, mu, e), contacts.PHYSICS_OPTIONS)
    for friction in SLIDE_FRICTIONS:
        row = [slides[(0.5, friction, v)] for v in SLIDE_SPEEDS]
        log(f"  mu = {friction:.2f}: distance error " + " ".join(_pct(s.distance_ratio) + "%" for s in row))
    puck = SlideRig(contacts.PHYSICS_OPTIONS, contacts.pair_attributes(0.4, 0.5, 0.4, 0.5))
    puck.settle()
    puck_rest = PUCK_HALF_HEIGHT - float(puck.data.qpos[2])

    log("design study: stiffness and impedance")
    study = []
    for solimp, name in ((CONSTANT_SOLIMP, "constant solimp 0.99"), (SKIN_SOLIMP, "soft skin")):
        for stiffness in STUDY_STIFFNESSES:
            setting = dataclasses.replace(CHOSEN, stiffness=stiffness, solimp=solimp)
            study.append(restitution_study(setting, f"{name}, k = {stiffness:.0f}, 0.5 ms"))
            log(f"  {study[-1].label}: " + " ".join(f"{e:.3f}" for e in study[-1].errors))
    log("design study: timestep")
    timestep_study = []
    for timestep in STUDY_TIMESTEPS:
        if timestep == TIMESTEP:
            continue
        setting = dataclasses.replace(CHOSEN, timestep=timestep)
        timestep_study.append(restitution_study(setting, f"soft skin, k = {STIFFNESS:.0f}, {1000 * timestep:g} ms"))
        log(f"  {timestep_study[-1].label}: " + " ".join(f"{e:.3f}" for e in timestep_study[-1].errors))
    integrators = integrator_study(dampings[RESTITUTION_GRID.index(0.5)])
    log(f"design study: integrators: Euler vs implicitfast differ by {integrators[0]:.1e}; "
        f"discrete reaches e = {integrators[1]:.3f} without damping")
    log("design study: friction settings")
    friction_rows = []
    for label, setting in (
            ("MuJoCo default solimp, impratio 1, friction rows use solref",
             dataclasses.replace(CHOSEN, solimp=MUJOCO_DEFAULT_SOLIMP, impratio=1.0, friction_damping=None)),
            (f"MuJoCo default solimp, impratio {IMPRATIO:g}, friction damping {FRICTION_DAMPING:g}",
             dataclasses.replace(CHOSEN, solimp=MUJOCO_DEFAULT_SOLIMP)),
            (f"soft skin, impratio 1, friction damping {FRICTION_DAMPING:g}", dataclasses.replace(CHOSEN, impratio=1.0)),
            (f"soft skin, impratio {IMPRATIO:g}, friction damping {FRICTION_DAMPING:g} (chosen)", CHOSEN)):
        friction_rows.append(friction_study(setting, label))
        r = friction_rows[-1]
        log(f"  {label}: max {100 * r.max_error:.1f} %, tilt {math.degrees(r.max_tilt):.1f} deg, "
            f"lift {1000 * r.max_lift:.2f} mm, creep {1000 * r.creep_speed:.3f} mm/s")

    impact = check_impact_class(contacts)
    runtime = time.time() - started
    atomic_write(DOC_PATH, calibration_markdown(checks, interpolation, friction_oblique, rest, puck_rest, slides,
                                                study, timestep_study, integrators, friction_rows, impact, runtime))
    log(f"wrote {DOC_PATH.relative_to(REPO)} ({runtime:.0f} s)")
    failures = [c.target for c in checks + impact.checks if c.max_error > RESTITUTION_TOLERANCE]
    failures += [k for k, s in (slides | impact.slides).items() if abs(s.distance_ratio - 1) > SLIDE_TOLERANCE]
    if failures:
        log(f"OUT OF TOLERANCE: {failures}")
        sys.exit(1)


if __name__ == "__main__":
    main()
