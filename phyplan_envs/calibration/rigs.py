"""The measuring rigs: a ball dropped onto a surface (restitution) and a puck slid on a table
(friction), each a tiny MJCF model with one explicit contact pair."""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable, Sequence

import mujoco
import numpy as np
from dm_control import mjcf

from phyplan_envs.calibration.settings import (BALL_RADIUS, CONTACT_PHASES, MAX_IMPACT_STEPS, PUCK_HALF_HEIGHT,
                                               PUCK_MASS, PUCK_RADIUS, SETTLE_TIME, SLIDE_FRICTIONS,
                                               SLIDE_RESTITUTIONS, SLIDE_SPEEDS, TABLE_HALF_LENGTH)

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


