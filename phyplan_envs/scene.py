"""Composing a task's scene with PyMJCF and compiling it once into a MuJoCo model.

The compiled scene holds every tool variant for every slot (parked out of sight below the floor
until a trial places it), the task's fixtures, the goal (a mocap body moved per context) and the
moving object, with one explicit contact pair between the object and every geom that can touch it.
"""
from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
from dm_control import mjcf

from phyplan_envs import catalog, contacts
from phyplan_envs.builder import Fixture, SceneBuilder
from phyplan_envs.catalog import ToolKind
from phyplan_envs.perception import look_at_axes
from phyplan_envs.task import Task
from phyplan_envs.tools import ToolEntity, add_geom, build_tool

PARKING_DEPTH = -3.0  # unused tools wait below the floor, out of every camera's view
PARKING_SPACING = 1.0
# The object bounces off a wedge at up to 8 m/s (Bounce): its pairs use the stiff impact contacts.
IMPACT_TOOLS = frozenset({ToolKind.WEDGE})

_GOAL_COLOUR = (0.85, 0.1, 0.1, 1.0)
WORKSPACE_CAMERA = "workspace"  # the fixed RGB-D camera of ``perception="camera"``


@dataclasses.dataclass
class ToolSlotEntry:
    """Indices of one tool variant built for one slot, in the compiled model."""

    kind: ToolKind
    mocap_id: int
    parking: np.ndarray
    hinge_qpos: int | None
    hinge_dof: int | None
    impact_geoms: tuple[int, ...] = ()  # geoms whose pairs use the impact contact class


@dataclasses.dataclass
class CompiledScene:
    """A task's compiled MuJoCo model and the indices the trial simulation needs."""

    task: Task
    model: mujoco.MjModel
    fixtures: tuple[Fixture, ...]
    object_body: int
    object_geom: int
    object_qpos: int  # address of the free joint's qpos (7 entries)
    object_dof: int  # address of the free joint's qvel (6 entries)
    goal_mocap: int
    terminal_geoms: frozenset[int]
    tools: list[dict[int, ToolSlotEntry]]  # per slot: option -> entry
    material_choice_pairs: list[list[int]]  # per material choice: the pair ids it re-frictions
    pair_sources: tuple[str, ...]  # per pair id: the fixture, or the tool variant, the object touches
    surface_materials: dict[str, catalog.Material]  # source -> its nominal material
    workspace_camera: int  # camera id of the task's fixed RGB-D camera


def _add_floor(scene: SceneBuilder) -> None:
    arena = scene.arena
    arena.asset.add("texture", name="grid", type="2d", builtin="checker", width=256, height=256,
                    rgb1=[0.82, 0.84, 0.86], rgb2=[0.72, 0.74, 0.77])
    arena.asset.add("material", name="grid", texture="grid", texrepeat=[8, 8], reflectance=0.0)
    arena.asset.add("texture", name="sky", type="skybox", builtin="gradient", width=64, height=64,
                    rgb1=[0.95, 0.97, 1.0], rgb2=[0.7, 0.78, 0.88])
    floor = add_geom(arena.worldbody, name="floor", type="plane", size=[4, 4, 0.1], material="grid")
    arena.worldbody.add("light", name="sun", pos=[0.5, 0.5, 4.0], dir=[-0.1, -0.1, -1], directional="true",
                        diffuse=[0.5, 0.5, 0.5])
    scene.add_contact_geom(floor, catalog.FLOOR, "floor", terminal=True)


def _add_goal(scene: SceneBuilder, task: Task) -> mjcf.Element:
    body = scene.arena.worldbody.add("body", name="goal", mocap="true", pos=[0, 0, task.goal.height])
    h = task.goal.half_size
    if task.goal.kind == "marker":
        add_geom(body, name="goal_marker", type="box", size=[h, h, 0.0005], pos=[0, 0, 0.0005],
                 rgba=_GOAL_COLOUR)
        return body
    t, wall_half_height = task.goal.wall_half_thickness, task.goal.wall_height / 2
    walls = (("north", [0, h + t, wall_half_height], [h + 2 * t, t, wall_half_height]),
             ("south", [0, -h - t, wall_half_height], [h + 2 * t, t, wall_half_height]),
             ("east", [h + t, 0, wall_half_height], [t, h, wall_half_height]),
             ("west", [-h - t, 0, wall_half_height], [t, h, wall_half_height]))
    for name, pos, size in walls:
        geom = add_geom(body, name=f"goal_wall_{name}", type="box", pos=pos, size=size, rgba=_GOAL_COLOUR)
        scene.add_contact_geom(geom, catalog.GOAL_BOX, "goal", terminal=True)
    add_geom(body, name="goal_floor_marker", type="box", size=[h, h, 0.0005], pos=[0, 0, 0.0005],
             rgba=(0.95, 0.6, 0.6, 1.0))
    return body


def _add_workspace_camera(scene: SceneBuilder, task: Task) -> None:
    placement = task.workspace_camera
    x_axis, y_axis = look_at_axes(placement.position, placement.target)
    scene.arena.worldbody.add("camera", name=WORKSPACE_CAMERA, pos=list(placement.position),
                              xyaxes=[*x_axis, *y_axis], fovy=placement.fovy)


def _add_object(scene: SceneBuilder, task: Task) -> tuple[mjcf.Element, mjcf.Element, mjcf.Element]:
    """The moving object; returns its body, its geom and the geom a pendulum's bob strikes."""
    spec = task.object
    body = scene.arena.worldbody.add("body", name=spec.kind, pos=list(spec.start))
    body.add("freejoint", name=f"{spec.kind}_free")
    if spec.kind == "ball":
        geom = add_geom(body, name=spec.kind, type="sphere", size=[spec.radius], mass=spec.mass,
                        rgba=(0.95, 0.95, 0.2, 1.0))
        return body, geom, geom
    geom = add_geom(body, name=spec.kind, type="cylinder", size=[spec.radius, spec.half_height],
                    mass=spec.mass, rgba=(0.2, 0.2, 0.25, 1.0))
    # The bob's flat face meets the puck's side along a vertical line. MuJoCo resolves that line into
    # two rim contacts; the bob keeps rotating through the ~7 ms soft contact, loads the lower rim
    # more and tips the puck 15-20 degrees. An invisible, massless sphere inscribed at mid-height
    # gives the same horizontal contact, through the centre of mass: the strike cannot tip the puck.
    strike = add_geom(body, name=f"{spec.kind}_strike_face", type="sphere", size=[spec.radius], mass=0,
                      group=3, rgba=(0, 0, 0, 0))
    return body, geom, strike


def _add_tools(scene: SceneBuilder, task: Task) -> list[dict[int, tuple[ToolEntity, mjcf.Element, np.ndarray]]]:
    per_slot = []
    for slot_index, slot in enumerate(task.slots):
        entries = {}
        for variant in catalog.TOOL_CATALOG[1:]:
            entity = build_tool(variant, f"{slot.name}_{variant.name}")
            parking = np.array([PARKING_SPACING * variant.option, PARKING_SPACING * 2 * slot_index,
                                PARKING_DEPTH])
            frame = scene.arena.worldbody.attach(entity.mjcf_model)
            frame.mocap = "true"
            frame.pos = parking.tolist()
            for geom in entity.collision_geoms:
                scene.add_contact_geom(geom, variant.material, strikes=variant.kind is ToolKind.PENDULUM,
                                       impact=variant.kind in IMPACT_TOOLS)
            entries[variant.option] = (entity, frame, parking)
        per_slot.append(entries)
    return per_slot


def build_scene(task: Task) -> CompiledScene:
    """Compose ``task``'s scene with every tool variant in every slot and compile it once."""
    scene = SceneBuilder(task.name.lower())
    _add_floor(scene)
    task.build_fixtures(scene)
    goal_body = _add_goal(scene, task)
    object_body, object_geom, strike_face = _add_object(scene, task)
    tools = _add_tools(scene, task)
    _add_workspace_camera(scene, task)

    # A tool's geoms name their variant (one physical tool, whichever slot holds it).
    tool_variants = {id(geom): entity.variant.name for entries in tools for entity, _, _ in entries.values()
                     for geom in entity.collision_geoms}
    pair_fixtures, pair_sources, surface_materials = [], [], {}
    for index, touch in enumerate(scene.contact_geoms):
        attrs = contacts.pair_attributes(task.object.material.friction, task.object.material.restitution,
                                         touch.material.friction, touch.material.restitution, touch.impact)
        scene.arena.contact.add("pair", name=f"pair_{index}", geom1=strike_face if touch.strikes else object_geom,
                                geom2=touch.geom, **attrs)
        pair_fixtures.append(touch.fixture)
        source = touch.fixture if touch.fixture is not None else tool_variants[id(touch.geom)]
        pair_sources.append(source)
        surface_materials.setdefault(source, touch.material)

    model = mujoco.MjModel.from_xml_string(scene.arena.to_xml_string(), scene.arena.get_assets())

    def geom_id(element: mjcf.Element) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, element.full_identifier)

    terminal = frozenset(geom_id(touch.geom) for touch in scene.contact_geoms if touch.terminal)
    tool_index = []
    for entries in tools:
        slot_entries = {}
        for option, (entity, frame, parking) in entries.items():
            body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, frame.full_identifier)
            hinge_qpos = hinge_dof = None
            if entity.hinge is not None:
                joint = model.joint(entity.hinge.full_identifier)
                hinge_qpos, hinge_dof = int(joint.qposadr[0]), int(joint.dofadr[0])
            impact = tuple(geom_id(g) for g in entity.collision_geoms) if entity.variant.kind in IMPACT_TOOLS else ()
            slot_entries[option] = ToolSlotEntry(entity.variant.kind, int(model.body_mocapid[body_id]),
                                                 parking, hinge_qpos, hinge_dof, impact)
        tool_index.append(slot_entries)
    choice_pairs = [[model.pair(f"pair_{i}").id for i, fixture in enumerate(pair_fixtures)
                     if fixture == choice.fixture] for choice in task.material_choices]
    for choice, pair_ids in zip(task.material_choices, choice_pairs):
        if not pair_ids:
            raise ValueError(f"material choice {choice.name!r} names no fixture {choice.fixture!r}")

    object_joint = model.joint(f"{task.object.kind}_free")
    object_body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, object_body.full_identifier)
    return CompiledScene(
        task=task,
        model=model,
        fixtures=tuple(scene.fixtures),
        object_body=object_body_id,
        object_geom=geom_id(object_geom),
        object_qpos=int(object_joint.qposadr[0]),
        object_dof=int(object_joint.dofadr[0]),
        goal_mocap=int(model.body_mocapid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY,
                                                            goal_body.full_identifier)]),
        terminal_geoms=terminal,
        tools=tool_index,
        material_choice_pairs=choice_pairs,
        pair_sources=tuple(pair_sources),
        surface_materials=surface_materials,
        workspace_camera=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, WORKSPACE_CAMERA),
    )
