"""Skill labs: small MuJoCo scenes that record the data the skill models learn from.

Every lab uses the tasks' contact physics: ``phyplan_envs.contacts.PHYSICS_OPTIONS`` for the
``<option>`` and ``phyplan_envs.contacts.pair_attributes`` for every ``<pair>``, and the tasks'
objects and tools (``phyplan_envs.tools`` entities; sizes and masses in docs/tasks.md section 1).
A lab never builds or reads a task's scene. Datasets are plain ``.npz`` files in a cache directory::

    python -m phyplan_agents.phyplan.pinn.lab.skill_scenes --skill all --cache-dir ~/.cache/phyplan/skill_lab

========= =============================================================================
dataset   what is recorded
========= =============================================================================
swing     a pendulum swinging freely from (theta0, omega0): theta(t)
slide     a puck sliding on a plane from speed v0 with pair friction mu: s(t)
throw     a ball in free flight from (vz0, vh0): dz(t), dh(t)
impact    a ball hitting a plane along its normal at speed v, pair restitution e, in each
          contact class (standard, the wedges' impact class): the normal speed after, and how
          long the contact lasted
incline   a ball falling vertically onto a 45-degree incline: velocity and exit point after
wall      a ball flying horizontally into a vertical wall: velocity and exit point after
strike    a pendulum bob striking a ball on a frictionless pillar / a puck on a table
========= =============================================================================
"""
from __future__ import annotations

import argparse
import io
import math
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np
from dm_control import mjcf

from phyplan_agents.phyplan.pinn.skill_models import slide_spec, swing_spec, throw_spec
from phyplan_envs import catalog, contacts, files
from phyplan_envs.catalog import Material
from phyplan_envs.task import STANDARD_BALL, STANDARD_PUCK
from phyplan_envs.tools import (BOB_HALF_SIZE, PENDULUM_LENGTH, ToolControls, add_geom, build_tool, place_as_striker,
                                yaw_quaternion)

SAMPLE_PERIOD = 0.005  # s between recorded samples of a trajectory


class Lab:
    """A lab scene under construction: no floor unless added, the tasks' physics options."""

    def __init__(self, name: str):
        self.arena = mjcf.RootElement(model=name)
        self.arena.compiler.angle = "radian"  # MJCF's default unit for euler is degrees
        for key, value in contacts.PHYSICS_OPTIONS.items():
            setattr(self.arena.option, key, value)

    def add_free_object(self, kind: str, position: tuple[float, float, float], name: str = "object") -> mjcf.Element:
        """The task's ball (``kind="ball"``, 1 kg) or puck on a free joint; returns its geom."""
        return self.add_struck_object(kind, position, name)[0]

    def add_struck_object(self, kind: str, position: tuple[float, float, float], name: str = "object"
                          ) -> tuple[mjcf.Element, mjcf.Element]:
        """The object and the geom a bob strikes: the ball itself, or the puck's inscribed sphere
        (massless, at mid-height), as in the tasks' scenes."""
        spec = STANDARD_BALL if kind == "ball" else STANDARD_PUCK
        body = self.arena.worldbody.add("body", name=name, pos=list(position))
        body.add("freejoint", name=f"{name}_free")
        if kind == "ball":
            geom = add_geom(body, name=name, type="sphere", size=[spec.radius], mass=spec.mass)
            return geom, geom
        geom = add_geom(body, name=name, type="cylinder", size=[spec.radius, spec.half_height], mass=spec.mass)
        return geom, add_geom(body, name=f"{name}_strike_face", type="sphere", size=[spec.radius], mass=0)

    def add_plane(self, name: str, position=(0.0, 0.0, 0.0), euler=(0.0, 0.0, 0.0)) -> mjcf.Element:
        """An infinite plane (its normal is +z turned by ``euler``, radians)."""
        return add_geom(self.arena.worldbody, name=name, type="plane", size=[5, 5, 0.1], pos=list(position),
                        euler=list(euler))

    def add_box(self, name: str, position, half_size) -> mjcf.Element:
        """A fixed box (a support, a table)."""
        return add_geom(self.arena.worldbody, name=name, type="box", pos=list(position), size=list(half_size))

    def add_pair(self, geom_a: mjcf.Element, geom_b: mjcf.Element, material_a: Material, material_b: Material,
                 impact: bool = False) -> None:
        """The explicit contact pair of two geoms, with the tasks' ``pair_attributes`` (``impact``: the
        impact contact class, which the scene must step at ``contacts.IMPACT.timestep``)."""
        attrs = contacts.pair_attributes(material_a.friction, material_a.restitution,
                                         material_b.friction, material_b.restitution, impact=impact)
        self.arena.contact.add("pair", geom1=geom_a, geom2=geom_b, **attrs)

    def compile(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """The compiled model and a fresh data."""
        model = mujoco.MjModel.from_xml_string(self.arena.to_xml_string(), self.arena.get_assets())
        return model, mujoco.MjData(model)


def pair_material(friction: float, restitution: float) -> Material:
    """A material that, paired with itself, gives exactly this pair friction and restitution."""
    return Material(friction, restitution)


def _steps(model: mujoco.MjModel, duration: float) -> int:
    return max(1, round(duration / model.opt.timestep))


# --- free motions: the PINN datasets ------------------------------------------------------------------
def record_swing(n_trajectories: int = 40, seed: int = 0, duration: float | None = None,
                 theta0s: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Free swings of the tasks' pendulums over the swinging PINN's domain; half start from rest.

    ``theta0s`` (all from rest) and ``duration`` override the domain (the extrapolation study).
    """
    bounds = swing_spec().bounds
    duration = bounds["t"][1] if duration is None else duration
    rng = np.random.default_rng(seed)
    pendulums = catalog.options_of_kind(catalog.ToolKind.PENDULUM)
    rows: list[tuple[int, float, float, float, float]] = []
    n_trajectories = n_trajectories if theta0s is None else len(theta0s)
    for index in range(n_trajectories):
        lab = Lab("swing")
        entity = build_tool(catalog.tool_variant(pendulums[index % len(pendulums)]), "pendulum")
        lab.arena.worldbody.attach(entity.mjcf_model)
        model, data = lab.compile()
        joint = model.joint(entity.hinge.full_identifier)
        if theta0s is None:
            theta0 = rng.uniform(*bounds["theta0"])
            omega0 = 0.0 if index % 2 == 0 else rng.uniform(*bounds["omega0"])
        else:
            theta0, omega0 = float(theta0s[index]), 0.0
        data.qpos[joint.qposadr[0]] = theta0
        data.qvel[joint.dofadr[0]] = omega0
        chunk = _steps(model, SAMPLE_PERIOD)
        while data.time <= duration + 1e-9:
            rows.append((index, data.time, theta0, omega0, float(data.qpos[joint.qposadr[0]])))
            mujoco.mj_step(model, data, chunk)
    table = np.array(rows)
    return {"trajectory": table[:, 0].astype(int), "t": table[:, 1], "theta0": table[:, 2],
            "omega0": table[:, 3], "theta": table[:, 4]}


def record_slide(n_trajectories: int = 40, seed: int = 0, mus: np.ndarray | None = None,
                 v0s: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """The tasks' puck sliding on a plane until it stops, over the sliding PINN's domain.

    ``mus`` and ``v0s`` give the trajectories explicitly instead (the friction-estimation study).
    """
    bounds = slide_spec().bounds
    rng = np.random.default_rng(seed)
    if mus is None:
        mus = rng.uniform(*bounds["mu"], n_trajectories)
        v0s = rng.uniform(max(0.2, bounds["v0"][0]), bounds["v0"][1], n_trajectories)
    rows: list[tuple[int, float, float, float, float]] = []
    for index, (mu, v0) in enumerate(zip(mus, v0s)):
        lab = Lab("slide")
        plane = lab.add_plane("surface")
        puck = lab.add_free_object("puck", (0.0, 0.0, STANDARD_PUCK.half_height))
        lab.add_pair(puck, plane, pair_material(mu, 0.5), pair_material(mu, 0.5))
        model, data = lab.compile()
        data.qvel[0] = v0
        chunk = _steps(model, SAMPLE_PERIOD)
        stop_time = v0 / (mu * 9.81)
        while data.time <= stop_time + 1e-9:
            rows.append((index, data.time, mu, v0, float(data.qpos[0])))
            mujoco.mj_step(model, data, chunk)
    table = np.array(rows)
    return {"trajectory": table[:, 0].astype(int), "t": table[:, 1], "mu": table[:, 2], "v0": table[:, 3],
            "s": table[:, 4]}


def record_throw(n_trajectories: int = 40, seed: int = 0) -> dict[str, np.ndarray]:
    """The tasks' ball in free flight (nothing to hit), over the throwing PINN's domain."""
    bounds = throw_spec().bounds
    duration, vz0_range, vh0_range = bounds["t"][1], bounds["vz0"], bounds["vh0"]
    rng = np.random.default_rng(seed)
    rows: list[tuple[int, float, float, float, float, float]] = []
    for index in range(n_trajectories):
        lab = Lab("throw")
        lab.add_free_object("ball", (0.0, 0.0, 0.0))
        model, data = lab.compile()
        vz0, vh0 = rng.uniform(*vz0_range), rng.uniform(*vh0_range)
        data.qvel[0], data.qvel[2] = vh0, vz0
        chunk = _steps(model, SAMPLE_PERIOD)
        while data.time <= duration + 1e-9:
            rows.append((index, data.time, vz0, vh0, float(data.qpos[2]), float(data.qpos[0])))
            mujoco.mj_step(model, data, chunk)
    table = np.array(rows)
    return {"trajectory": table[:, 0].astype(int), "t": table[:, 1], "vz0": table[:, 2], "vh0": table[:, 3],
            "dz": table[:, 4], "dh": table[:, 5]}


# --- impacts: the collision model's data ---------------------------------------------------------------
def _track_contact(model: mujoco.MjModel, data: mujoco.MjData, distance: Callable[[], float],
                   max_time: float = 0.5) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Step until the object has touched (``distance`` < 0) and separated again.

    Returns the object's linear velocity at the last step before the touch and at the first step
    after the separation, its position at the separation, and the time in contact.
    """
    velocity_before = data.qvel[:3].copy()
    touch_time = None
    while data.time < max_time:
        mujoco.mj_step(model, data)
        inside = distance() < 0.0
        if touch_time is None:
            if inside:
                touch_time = data.time - model.opt.timestep
            else:
                velocity_before = data.qvel[:3].copy()
        elif not inside:
            return velocity_before, data.qvel[:3].copy(), data.qpos[:3].copy(), data.time - touch_time
    raise RuntimeError("the object did not touch and leave the surface in time")


def contact_source() -> dict:
    """The contact parameters the lab measures with, stored with the fitted tables (to tell when they are stale)."""
    def pair(impact: bool) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v
                for k, v in contacts.pair_attributes(0.0, 0.5, 0.0, 0.5, impact=impact).items()}

    return {"physics_options": contacts.PHYSICS_OPTIONS, "pair_0.5": pair(False),
            "impact_pair_0.5": pair(True), "impact_timestep": contacts.IMPACT.timestep}


def record_impacts(restitutions: tuple[float, ...] = tuple(np.round(np.arange(0.25, 1.001, 0.05), 2)),
                   speeds: tuple[float, ...] = (0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0),
                   repeats: int = 8, seed: int = 0, impact_classes: tuple[bool, ...] = (False, True)
                   ) -> dict[str, np.ndarray]:
    """A ball hitting a horizontal plane head-on at each (contact class, pair restitution, speed),
    ``repeats`` times; ``impact_classes`` lists the classes (False: standard, True: the wedges'
    impact class, stepped at its own finer timestep as the tasks step it near a wedge).

    A contact lasts only about 15 time steps, so its outcome depends on where within a step the
    touch falls: each repeat starts the ball a random fraction of a step above the surface.
    """
    rng = np.random.default_rng(seed)
    rows = []
    for impact in impact_classes:
        for e in restitutions:
            lab = Lab("impact")
            plane = lab.add_plane("surface")
            ball = lab.add_free_object("ball", (0.0, 0.0, STANDARD_BALL.radius))
            lab.add_pair(ball, plane, pair_material(0.0, e), pair_material(0.0, e), impact=impact)
            model, data = lab.compile()
            if impact:
                model.opt.timestep = contacts.IMPACT.timestep
            for v in speeds:
                for _ in range(repeats):
                    mujoco.mj_resetData(model, data)
                    data.qpos[2] = STANDARD_BALL.radius + rng.uniform(0.0, v * model.opt.timestep)
                    data.qvel[2] = -v
                    before, after, _, duration = _track_contact(model, data,
                                                                lambda: data.qpos[2] - STANDARD_BALL.radius)
                    rows.append((float(impact), e, v, -before[2], after[2] / -before[2], duration))
    table = np.array(rows)
    return {"impact": table[:, 0].astype(int), "restitution_nominal": table[:, 1], "speed_set": table[:, 2],
            "speed": table[:, 3], "restitution": table[:, 4], "duration": table[:, 5]}


def record_incline(restitutions: tuple[float, ...] = (0.3, 0.45, 0.55, 0.7),
                   drop_speeds: tuple[float, ...] = (2.0, 4.0, 6.0, 8.0), impact: bool = False
                   ) -> dict[str, np.ndarray]:
    """A ball falling vertically at speed v onto a 45-degree plane descending towards -y
    (``impact``: the pair of the impact contact class, as a wedge's incline, at its timestep).

    Records the velocity after the bounce (``vy``, ``vz``) and the exit point relative to the
    touch point (``dy``, ``dz``).
    """
    rows = []
    normal = np.array([0.0, -1.0, 1.0]) / math.sqrt(2)
    for e in restitutions:
        lab = Lab("incline")
        plane = lab.add_plane("incline", euler=(math.pi / 4, 0.0, 0.0))  # normal (0, -1, 1)/sqrt(2)
        ball = lab.add_free_object("ball", (0.0, 0.0, STANDARD_BALL.radius * math.sqrt(2)))
        lab.add_pair(ball, plane, pair_material(0.0, e), pair_material(0.0, e), impact=impact)
        model, data = lab.compile()
        if impact:
            model.opt.timestep = contacts.IMPACT.timestep
        for v in drop_speeds:
            mujoco.mj_resetData(model, data)
            data.qvel[2] = -v
            start = data.qpos[:3].copy()
            before, after, exit_point, _ = _track_contact(
                model, data, lambda: float(normal @ data.qpos[:3]) - STANDARD_BALL.radius)
            rows.append((e, v, -before[2], after[1], after[2], *(exit_point - start)[1:]))
    table = np.array(rows)
    return {"restitution_nominal": table[:, 0], "drop_speed": table[:, 1], "speed": table[:, 2],
            "vy": table[:, 3], "vz": table[:, 4], "dy": table[:, 5], "dz": table[:, 6]}


def record_wall(restitutions: tuple[float, ...] = (0.3, 0.45, 0.55, 0.7),
                speeds: tuple[float, ...] = (1.0, 2.0, 4.0)) -> dict[str, np.ndarray]:
    """A ball flying horizontally (speed v along +x) into a vertical wall, under gravity."""
    rows = []
    for e in restitutions:
        lab = Lab("wall")
        wall = lab.add_plane("wall", euler=(0.0, -math.pi / 2, 0.0))  # normal -x, at x = 0
        ball = lab.add_free_object("ball", (-STANDARD_BALL.radius, 0.0, 1.0))
        lab.add_pair(ball, wall, pair_material(0.0, e), pair_material(0.0, e))
        model, data = lab.compile()
        for v in speeds:
            mujoco.mj_resetData(model, data)
            data.qvel[0] = v
            start = data.qpos[:3].copy()
            before, after, exit_point, _ = _track_contact(model, data, lambda: -data.qpos[0] - STANDARD_BALL.radius)
            rows.append((e, before[0], after[0], after[2] - before[2], exit_point[2] - start[2]))
    table = np.array(rows)
    return {"restitution_nominal": table[:, 0], "speed": table[:, 1], "vx": table[:, 2], "dvz": table[:, 3],
            "dz": table[:, 4]}


def record_strikes(release_angles: tuple[float, ...] = (0.3, 0.6, 0.9, 1.2, 1.5),
                   table_frictions: tuple[float, ...] = (0.2, 0.45, 0.7)) -> dict[str, np.ndarray]:
    """Each pendulum of the catalog striking the ball on a pillar and the puck on a table.

    The pillar is the tasks' (friction 0, restitution 1); the table takes each of
    ``table_frictions``. The pendulum is mounted as in a striker slot. Records the bob speed just
    before the first contact, the object's horizontal speed when that contact ends and, for the
    puck, how far it slides before it stops.
    """
    rows = []
    cases = [("ball", STANDARD_BALL, catalog.PILLAR)] + [("puck", STANDARD_PUCK, Material(f, 0.5))
                                                         for f in table_frictions]
    for kind, spec, support_material in cases:
        for option in catalog.options_of_kind(catalog.ToolKind.PENDULUM):
            variant = catalog.tool_variant(option)
            lab = Lab("strike")
            support_top = 1.0
            support = lab.add_box("support", (0.0, 0.0, support_top - 0.5), (3.0, 3.0, 0.5))
            centre_z = support_top + spec.half_height
            obj, strike_face = lab.add_struck_object(kind, (0.0, 0.0, centre_z))
            entity = build_tool(variant, "pendulum")
            strike_z = max(centre_z, centre_z - spec.half_height + BOB_HALF_SIZE)  # as the tasks' striker slot
            placement = place_as_striker(variant.kind, np.array([0.0, 0.0, strike_z]), spec.radius,
                                         ToolControls(wedge_yaw=0.0, pendulum_plane=0.0, pendulum_release=0.0,
                                                      bridge_yaw=0.0))
            frame = lab.arena.worldbody.attach(entity.mjcf_model)
            frame.pos, frame.quat = placement.position.tolist(), yaw_quaternion(placement.yaw).tolist()
            lab.add_pair(obj, support, spec.material, support_material)
            lab.add_pair(strike_face, entity.collision_geoms[0], spec.material, variant.material)
            model, data = lab.compile()
            joint = model.joint(entity.hinge.full_identifier)
            bob = model.geom(entity.collision_geoms[0].full_identifier).id
            pair_friction = 0.5 * (spec.material.friction + support_material.friction)
            for theta in release_angles:
                mujoco.mj_resetData(model, data)
                data.qpos[joint.qposadr[0]] = theta
                mujoco.mj_forward(model, data)
                bob_speed, object_speed = _strike(model, data, bob, int(joint.dofadr[0]))
                distance = _slide_until_rest(model, data) if kind == "puck" else 0.0
                rows.append((0 if kind == "ball" else 1, variant.bob_mass, 0.5 * (variant.material.restitution
                             + spec.material.restitution), theta, pair_friction, bob_speed, object_speed, distance))
    table = np.array(rows)
    return {"object": table[:, 0].astype(int), "bob_mass": table[:, 1], "restitution_nominal": table[:, 2],
            "release": table[:, 3], "friction": table[:, 4], "bob_speed": table[:, 5], "object_speed": table[:, 6],
            "slide_distance": table[:, 7]}


def _slide_until_rest(model: mujoco.MjModel, data: mujoco.MjData, max_time: float = 4.0) -> float:
    """Step until the free object (the first body) is at rest; its horizontal distance from the origin."""
    chunk = _steps(model, SAMPLE_PERIOD)
    while data.time < max_time and np.linalg.norm(data.qvel[:2]) > 1e-3:
        mujoco.mj_step(model, data, chunk)
    return float(np.linalg.norm(data.qpos[:2]))


def _strike(model: mujoco.MjModel, data: mujoco.MjData, bob_geom: int, hinge_dof: int) -> tuple[float, float]:
    """Bob speed just before its first contact with the object, object speed when it ends."""

    def bob_touches() -> bool:
        geoms = data.contact.geom[:data.ncon]
        return bool(np.any((geoms == bob_geom).any(axis=1) & (data.contact.dist[:data.ncon] < 0)))

    bob_speed, touched = 0.0, False
    while data.time < 1.0:
        if not touched:
            bob_speed = abs(float(data.qvel[hinge_dof])) * PENDULUM_LENGTH
        mujoco.mj_step(model, data)
        mujoco.mj_forward(model, data)  # contacts of the new state (mj_step leaves the previous ones)
        if bob_touches():
            touched = True
        elif touched:
            return bob_speed, float(np.linalg.norm(data.qvel[:2]))
    raise RuntimeError("the bob never struck the object")


RECORDERS: dict[str, Callable[[], dict[str, np.ndarray]]] = {
    "swing": record_swing, "slide": record_slide, "throw": record_throw, "impact": record_impacts,
    "incline": record_incline, "wall": record_wall, "strike": record_strikes,
}


def default_cache_dir() -> Path:
    """Where the skill-lab datasets are kept: ``skill_lab`` in phyplan's cache folder."""
    return files.cache_dir() / "skill_lab"


def load_dataset(name: str, cache_dir: Path | None = None, refresh: bool = False) -> dict[str, np.ndarray]:
    """The dataset ``name`` from the cache (default: :func:`default_cache_dir`), recording it first if it
    is missing (or ``refresh``)."""
    path = Path(cache_dir or default_cache_dir()) / f"{name}.npz"
    if refresh or not path.exists():
        archive = io.BytesIO()
        np.savez(archive, **RECORDERS[name]())
        files.atomic_write(path, archive.getvalue())  # an interrupted recording leaves no truncated archive
    with np.load(path) as archive:
        return dict(archive)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skill", choices=[*RECORDERS, "all"], default="all")
    parser.add_argument("--cache-dir", type=Path, default=default_cache_dir())
    args = parser.parse_args(argv)
    for name in RECORDERS if args.skill == "all" else [args.skill]:
        data = load_dataset(name, args.cache_dir, refresh=True)
        print(f"{name}: {len(next(iter(data.values())))} rows -> {args.cache_dir / (name + '.npz')}")


if __name__ == "__main__":
    main()
