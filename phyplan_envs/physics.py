"""One set-and-release trial on a compiled scene: placing the tools, stepping, the terminal event.

Stepping is done in chunks of ``CHUNK_STEPS`` MuJoCo steps (``mj_step(m, d, n)``); only while the
object is close enough to a terminal surface that it could reach it within the next chunk is it
stepped one step at a time, so that the first terminal contact is found at the exact step.
Near a placed tool whose pairs use the stiff impact contacts (``contacts.IMPACT``) it is stepped
one step at a time too, and each step that could start or continue such a contact is made of
``contacts.IMPACT.substeps`` finer MuJoCo steps: the timestep that class is calibrated for.
"""
from __future__ import annotations

import dataclasses
from typing import Callable

import mujoco
import numpy as np

from phyplan_envs import catalog, contacts
from phyplan_envs.catalog import ToolKind
from phyplan_envs.control_layout import ControlLayout
from phyplan_envs.description import TrialStatus
from phyplan_envs.realism import ScenePhysics
from phyplan_envs.scene import CompiledScene
from phyplan_envs.tools import BOB_HALF_SIZE, place_as_striker, place_on_surface, yaw_quaternion

CHUNK_STEPS = 20
TIME_CAP = 4.0
REST_SPEED = 0.01  # m/s
REST_DURATION = 0.1  # s
MOVED_SPEED = 0.05  # m/s: the object has been set in motion
APPROACH_MARGIN = 0.005  # m, extra clearance before switching to single steps
IMPACT_MARGIN = 0.001  # m, extra clearance before a step is made of impact substeps
UNSTABLE_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS,
                     mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_CONTACTFULL,
                     mujoco.mjtWarning.mjWARN_CNSTRFULL)


@dataclasses.dataclass(frozen=True, eq=False)
class Trajectory:
    """The object's centre sampled at every chunk boundary (every 10 ms of simulated time).

    A single object (not a bare array) so that vector envs can batch infos of trials of
    different lengths.
    """

    time: np.ndarray  # (n,)
    position: np.ndarray  # (n, 3)

    def __eq__(self, other: object) -> bool:
        return (isinstance(other, Trajectory) and np.array_equal(self.time, other.time)
                and np.array_equal(self.position, other.position))

    __hash__ = None

    @classmethod
    def from_rows(cls, rows: list[tuple[float, float, float, float]]) -> "Trajectory":
        table = np.array(rows, dtype=float).reshape(-1, 4)
        return cls(table[:, 0].copy(), table[:, 1:].copy())


@dataclasses.dataclass
class TrialResult:
    """What happened in one trial."""

    outcome: np.ndarray  # object xy at the terminal event
    event: TrialStatus  # any but INVALID (an invalid construction is never simulated)
    sim_time: float
    trajectory: Trajectory
    warnings: tuple[str, ...] = ()


class TrialSimulator:
    """Owns the ``MjData`` of a compiled scene and runs trials on it.

    :param scene: the task's compiled scene.
    :param layout: the layout of the task's controls vector (``TaskDescription.layout``).
    """

    def __init__(self, scene: CompiledScene, layout: ControlLayout):
        self.scene = scene
        self.layout = layout
        self.model = scene.model
        self.data = mujoco.MjData(self.model)
        task = scene.task
        self._terminal_height = task.goal.wall_height
        self._object_extent = max(task.object.radius, task.object.half_height)
        self._chunk_time = CHUNK_STEPS * self.model.opt.timestep
        self._terminal_geoms = np.array(sorted(scene.terminal_geoms))
        self._floor_geom = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        self.impact_substeps = contacts.IMPACT.substeps
        self._impact_geoms: tuple[int, ...] = ()  # of the tools placed for the trial
        impact_geoms = [g for entries in scene.tools for entry in entries.values() for g in entry.impact_geoms]
        self._impact_pairs = frozenset(np.flatnonzero(np.isin(self.model.pair_geom2, impact_geoms)).tolist())
        # What set_physics scales from, so that contexts never compound.
        self._object_friction = task.object.material.friction
        self._nominal_body_mass = self.model.body_mass.copy()
        self._nominal_body_inertia = self.model.body_inertia.copy()

    # --- set-up -----------------------------------------------------------------------------------
    def set_up(self, goal: np.ndarray, tool_options: tuple[int, ...], material_choices: tuple[float, ...],
               controls: np.ndarray, placement_offsets: np.ndarray | None = None) -> None:
        """Reset the data and place goal, tools and object for a trial (controls already validated).

        ``placement_offsets`` (n_slots, 2), if given, moves each slot's tool in x and y: the robot's
        placement error in the realistic setting.
        """
        scene, task, model, data = self.scene, self.scene.task, self.model, self.data
        mujoco.mj_resetData(model, data)  # also puts every tool back at its parking spot
        self._impact_geoms = tuple(g for slot_index, option in enumerate(tool_options) if option
                                   for g in scene.tools[slot_index][option].impact_geoms)
        data.mocap_pos[scene.goal_mocap] = (goal[0], goal[1], task.goal.height)
        extras = self.layout.extras(controls)
        start = task.object_start(extras)
        for slot_index, (slot, option) in enumerate(zip(task.slots, tool_options)):
            if option == 0:
                continue
            entry = scene.tools[slot_index][option]
            tool_controls = self.layout.tool_controls(controls, slot_index)
            if slot.kind == "striker":
                strike_z = max(start[2], start[2] - task.object.half_height + BOB_HALF_SIZE)
                placement = place_as_striker(entry.kind, np.array([start[0], start[1], strike_z]),
                                             task.object.radius, tool_controls)
            else:
                placement = place_on_surface(entry.kind, task.slot_anchor(slot_index, extras), tool_controls)
            position = placement.position
            if placement_offsets is not None:
                position = position + np.array([*placement_offsets[slot_index], 0.0])
            data.mocap_pos[entry.mocap_id] = position
            data.mocap_quat[entry.mocap_id] = yaw_quaternion(placement.yaw)
            if entry.kind is ToolKind.PENDULUM:
                data.qpos[entry.hinge_qpos] = placement.hinge_angle
        for pair_ids, friction in zip(scene.material_choice_pairs, material_choices):
            pair_friction = 0.5 * (self._object_friction + friction)
            model.pair_friction[pair_ids, 0:2] = pair_friction
        data.qpos[scene.object_qpos:scene.object_qpos + 3] = start
        data.qpos[scene.object_qpos + 3:scene.object_qpos + 7] = (1.0, 0.0, 0.0, 0.0)
        mujoco.mj_forward(model, data)

    def set_physics(self, physics: ScenePhysics) -> None:
        """Give every contact pair and pendulum bob a context's true values (no recompilation).

        Pair friction and restitution (through its calibrated damping) are recomputed from the
        true materials; a material choice's pairs are re-frictioned per trial by ``set_up`` with the
        true object friction kept here. A bob's arm body (the bob and a 0.1 g rod) has its mass and
        inertia scaled by the true-to-nominal bob mass ratio.
        """
        model, scene = self.model, self.scene
        for pair_id, source in enumerate(scene.pair_sources):
            friction, restitution = physics.pair(physics.surfaces[source])
            model.pair_friction[pair_id, 0:2] = friction
            contact_class = contacts.IMPACT if pair_id in self._impact_pairs else contacts.STANDARD
            model.pair_solref[pair_id] = contact_class.solref_for_restitution(restitution)
        self._object_friction = physics.object.friction
        for entries in scene.tools:
            for option, entry in entries.items():
                if entry.hinge_dof is None:
                    continue
                body = model.dof_bodyid[entry.hinge_dof]
                ratio = physics.bob_masses[option] / catalog.tool_variant(option).bob_mass
                model.body_mass[body] = self._nominal_body_mass[body] * ratio
                model.body_inertia[body] = self._nominal_body_inertia[body] * ratio
        mujoco.mj_setConst(model, self.data)  # the constants that depend on the masses

    # --- queries ----------------------------------------------------------------------------------
    def object_position(self) -> np.ndarray:
        return self.data.qpos[self.scene.object_qpos:self.scene.object_qpos + 3].copy()

    def object_velocity(self) -> np.ndarray:
        return self.data.qvel[self.scene.object_dof:self.scene.object_dof + 3].copy()

    def _terminal_contact(self) -> TrialStatus | None:
        """FLOOR or GOAL if the object now touches a terminal geom, else None."""
        data = self.data
        n = data.ncon
        if n == 0:
            return None
        geoms = data.contact.geom[:n]
        touching = data.contact.dist[:n] <= 0.0
        obj = self.scene.object_geom
        other = np.where(geoms[:, 0] == obj, geoms[:, 1], np.where(geoms[:, 1] == obj, geoms[:, 0], -1))
        hits = other[touching & np.isin(other, self._terminal_geoms)]
        if hits.size == 0:
            return None
        return TrialStatus.FLOOR if self._floor_geom in hits else TrialStatus.GOAL

    def _impact_clearance(self, limit: float) -> float:
        """Distance from the object to the nearest placed impact geom (``limit`` if farther).

        Geom poses are those of the last collision pass, one step before the current state.
        """
        obj = self.scene.object_geom
        return min((mujoco.mj_geomDistance(self.model, self.data, obj, geom, limit, None)
                    for geom in self._impact_geoms), default=limit)

    def _step(self, dt: float, gravity: float) -> None:
        """One scene step; ``impact_substeps`` finer steps if an impact contact is within reach."""
        model, data = self.model, self.data
        speed = float(np.linalg.norm(self.object_velocity()))
        # The poses are one step old: allow for that step and for the next one.
        reach = 2 * (speed * dt + gravity * dt ** 2) + IMPACT_MARGIN
        if self.impact_substeps == 1 or self._impact_clearance(reach) >= reach:
            mujoco.mj_step(model, data)
            return
        model.opt.timestep = dt / self.impact_substeps
        try:
            mujoco.mj_step(model, data, self.impact_substeps)
        finally:
            model.opt.timestep = dt

    def _unstable(self) -> tuple[str, ...]:
        names = tuple(mujoco.mjtWarning(w).name for w in UNSTABLE_WARNINGS if self.data.warning[w].number > 0)
        if not names and not (np.all(np.isfinite(self.data.qpos)) and np.all(np.isfinite(self.data.qvel))):
            names = ("non-finite state",)
        return names

    # --- the trial --------------------------------------------------------------------------------
    def run(self, on_chunk: Callable[[mujoco.MjData], None] | None = None) -> TrialResult:
        """Step from the release to the terminal event (``set_up`` first)."""
        model, data = self.model, self.data
        dt = model.opt.timestep
        gravity = -model.opt.gravity[2]
        start_xy = self.object_position()[:2]
        rows = [(data.time, *self.object_position())]
        has_moved, rest_time, event = False, 0.0, TrialStatus.TIME_CAP
        while data.time < TIME_CAP - 0.5 * dt:
            position, velocity = self.object_position(), self.object_velocity()
            clearance = position[2] - self._object_extent - self._terminal_height
            speed = float(np.linalg.norm(velocity))
            reach = speed * self._chunk_time + 0.5 * gravity * self._chunk_time ** 2 + APPROACH_MARGIN
            if clearance <= reach or self._impact_clearance(reach + speed * dt) < reach + speed * dt:
                hit = None
                for _ in range(CHUNK_STEPS):
                    self._step(dt, gravity)
                    hit = self._terminal_contact()
                    if hit:
                        break
                if hit:
                    event = hit
                    break
            else:
                mujoco.mj_step(model, data, CHUNK_STEPS)
            warnings = self._unstable()
            if warnings:
                return TrialResult(start_xy, TrialStatus.UNSTABLE, float(data.time), Trajectory.from_rows(rows),
                                   warnings)
            position = self.object_position()
            rows.append((data.time, *position))
            if on_chunk is not None:
                on_chunk(data)
            speed = float(np.linalg.norm(self.object_velocity()))
            has_moved = has_moved or speed > MOVED_SPEED
            if speed < REST_SPEED and (has_moved or np.max(np.abs(data.qvel)) < REST_SPEED):
                rest_time += self._chunk_time
                if rest_time >= REST_DURATION - 1e-9:
                    event = TrialStatus.REST
                    break
            else:
                rest_time = 0.0
        position = self.object_position()
        if rows[-1][0] != data.time:
            rows.append((data.time, *position))
            if on_chunk is not None:
                on_chunk(data)
        return TrialResult(position[:2].copy(), event, float(data.time), Trajectory.from_rows(rows))
