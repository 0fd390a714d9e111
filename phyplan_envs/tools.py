"""The three tools as PyMJCF entities, and where a tool goes when it is placed in a slot.

Every tool is built once per slot when a task's model is compiled and attached to the world through
a mocap frame: placing a tool for a trial only moves its mocap frame (no recompilation), and tools
that are not part of the trial's construction wait at a parking spot far from the scene.

Geometry (docs/tasks.md section 1.5): the pendulum's pivot is 0.33 above its mount point, its cubic bob
(side 0.03) hangs 0.30 below the pivot on a massless rod; the wedge is a 0.3 x 0.3 x 0.02 plate with
a solid 45-degree incline rising towards local +y from y = -0.14 to y = +0.14 (its vertical back
face is the back wall); the bridge is a 0.25 x 0.125 x 0.05 deck with low side rails on two stands,
deck top 0.31 above its base.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from dm_control import mjcf

from phyplan_envs.catalog import ToolKind, ToolVariant
from phyplan_envs.control_layout import ToolControls

PENDULUM_PIVOT_HEIGHT = 0.33
PENDULUM_LENGTH = 0.30  # pivot to bob centre
BOB_HALF_SIZE = 0.015
ROD_RADIUS = 0.005
ROD_MASS = 1e-4  # "negligible": keeps MuJoCo's inertia positive without changing the swing

WEDGE_HALF_WIDTH = 0.15
WEDGE_PLATE_THICKNESS = 0.02
WEDGE_INCLINE_HALF_SPAN = 0.14
WEDGE_TOP_HEIGHT = WEDGE_PLATE_THICKNESS + 2 * WEDGE_INCLINE_HALF_SPAN  # 45 degrees: rise = run

BRIDGE_DECK_HALF_SIZE = (0.125, 0.0625, 0.025)
BRIDGE_DECK_TOP = 0.31
BRIDGE_RAIL_HALF_SIZE = (0.125, 0.0025, 0.0075)
BRIDGE_STAND_HALF_WIDTH = 0.01

HELD_ABOVE_CLEARANCE = 0.1  # a wedge or bridge in a striker slot hangs this far above the object

_COLOURS = {
    ToolKind.WEDGE: (0.25, 0.45, 0.85, 1.0),
    ToolKind.PENDULUM: (0.85, 0.55, 0.15, 1.0),
    ToolKind.BRIDGE: (0.45, 0.3, 0.2, 1.0),
}
_FRAME_COLOUR = (0.6, 0.6, 0.6, 1.0)


@dataclasses.dataclass
class ToolEntity:
    """A built tool: its PyMJCF model and the geoms that take part in contacts."""

    variant: ToolVariant
    mjcf_model: mjcf.RootElement
    collision_geoms: list[mjcf.Element]
    hinge: mjcf.Element | None = None  # the pendulum's swing joint


def add_geom(parent: mjcf.Element, **attributes) -> mjcf.Element:
    """Add a geom that collides only through explicit ``<pair>`` elements (contype = conaffinity = 0)."""
    return parent.add("geom", contype=0, conaffinity=0, **attributes)


def yaw_quaternion(yaw: float) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation by ``yaw`` about the vertical axis."""
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def _build_pendulum(variant: ToolVariant, name: str) -> ToolEntity:
    model = mjcf.RootElement(model=name)
    colour = _COLOURS[ToolKind.PENDULUM]
    # Visual frame: a post beside the swing plane and a cross-bar carrying the pivot.
    add_geom(model.worldbody, type="cylinder", size=[0.006, PENDULUM_PIVOT_HEIGHT / 2],
             pos=[0, 0.06, PENDULUM_PIVOT_HEIGHT / 2], rgba=_FRAME_COLOUR, mass=0)
    add_geom(model.worldbody, type="cylinder", size=[0.006, 0.03], pos=[0, 0.03, PENDULUM_PIVOT_HEIGHT],
             euler=[90, 0, 0], rgba=_FRAME_COLOUR, mass=0)  # MJCF angles are in degrees
    # The swing: positive hinge angle lifts the bob towards local -x, so it swings through +x.
    arm = model.worldbody.add("body", name="arm", pos=[0, 0, PENDULUM_PIVOT_HEIGHT])
    hinge = arm.add("joint", name="swing", type="hinge", axis=[0, 1, 0], damping=0)
    add_geom(arm, name="rod", type="capsule", fromto=[0, 0, 0, 0, 0, -(PENDULUM_LENGTH - BOB_HALF_SIZE)],
             size=[ROD_RADIUS], mass=ROD_MASS, rgba=_FRAME_COLOUR)
    bob = add_geom(arm, name="bob", type="box", size=[BOB_HALF_SIZE] * 3, pos=[0, 0, -PENDULUM_LENGTH],
                   mass=variant.bob_mass, rgba=colour)
    return ToolEntity(variant, model, [bob], hinge)


def _build_wedge(variant: ToolVariant, name: str) -> ToolEntity:
    model = mjcf.RootElement(model=name)
    colour = _COLOURS[ToolKind.WEDGE]
    w, t, s = WEDGE_HALF_WIDTH, WEDGE_PLATE_THICKNESS, WEDGE_INCLINE_HALF_SPAN
    # A solid triangular prism (one convex mesh) so a ball cannot slip under the incline.
    vertices = [[x, -s, t] for x in (-w, w)] + [[x, s, t] for x in (-w, w)] + [[x, s, t + 2 * s] for x in (-w, w)]
    model.asset.add("mesh", name="incline", vertex=np.ravel(vertices).tolist())
    plate = add_geom(model.worldbody, name="plate", type="box", size=[w, w, t / 2], pos=[0, 0, t / 2],
                     rgba=colour)
    incline = add_geom(model.worldbody, name="incline", type="mesh", mesh="incline", rgba=colour)
    return ToolEntity(variant, model, [plate, incline])


def _build_bridge(variant: ToolVariant, name: str) -> ToolEntity:
    model = mjcf.RootElement(model=name)
    colour = _COLOURS[ToolKind.BRIDGE]
    dx, dy, dz = BRIDGE_DECK_HALF_SIZE
    deck_centre = BRIDGE_DECK_TOP - dz
    deck = add_geom(model.worldbody, name="deck", type="box", size=[dx, dy, dz], pos=[0, 0, deck_centre],
                    rgba=colour)
    rx, ry, rz = BRIDGE_RAIL_HALF_SIZE
    rails = [add_geom(model.worldbody, name=f"rail_{side}", type="box", size=[rx, ry, rz],
                      pos=[0, sign * (dy - ry), BRIDGE_DECK_TOP + rz], rgba=colour)
             for side, sign in (("left", 1), ("right", -1))]
    stand_half_height = (BRIDGE_DECK_TOP - 2 * dz) / 2
    stands = [add_geom(model.worldbody, name=f"stand_{end}", type="box",
                       size=[BRIDGE_STAND_HALF_WIDTH, dy, stand_half_height],
                       pos=[sign * (dx - BRIDGE_STAND_HALF_WIDTH), 0, stand_half_height], rgba=colour)
              for end, sign in (("near", -1), ("far", 1))]
    return ToolEntity(variant, model, [deck, *rails, *stands])


_BUILDERS = {ToolKind.PENDULUM: _build_pendulum, ToolKind.WEDGE: _build_wedge, ToolKind.BRIDGE: _build_bridge}


def build_tool(variant: ToolVariant, name: str) -> ToolEntity:
    """Build the PyMJCF entity of a (non-empty) catalog variant, with the model name ``name``."""
    if variant.kind is ToolKind.EMPTY:
        raise ValueError("the empty tool option has no entity")
    return _BUILDERS[variant.kind](variant, name)


@dataclasses.dataclass(frozen=True)
class Placement:
    """Where a tool's mocap frame goes for a trial, and the pendulum's release angle."""

    position: np.ndarray
    yaw: float
    hinge_angle: float = 0.0


def strike_direction(pendulum_plane: float) -> np.ndarray:
    """Horizontal unit vector along which a pendulum with swing plane psi sends the object."""
    return np.array([math.sin(pendulum_plane), -math.cos(pendulum_plane)])


def place_on_surface(kind: ToolKind, anchor: np.ndarray, controls: ToolControls) -> Placement:
    """A tool standing on a surface (floor, gap) with its base at ``anchor`` (x, y, surface z)."""
    if kind is ToolKind.WEDGE:
        return Placement(anchor, controls.wedge_yaw)
    if kind is ToolKind.BRIDGE:
        return Placement(anchor, controls.bridge_yaw)
    # Local +x of the pendulum frame is the direction the bob moves at the bottom of its arc.
    return Placement(anchor, controls.pendulum_plane - math.pi / 2, controls.pendulum_release)


def place_as_striker(kind: ToolKind, strike_point: np.ndarray, object_radius: float,
                     controls: ToolControls) -> Placement:
    """A tool in a slot above an object at rest.

    A pendulum is mounted so that its bob, at the bottom of its arc, touches the object centre to
    centre at ``strike_point``; a wedge or bridge there is held above the object, where it cannot
    interact with anything (nothing else moves in such a trial).
    """
    if kind is ToolKind.PENDULUM:
        u = strike_direction(controls.pendulum_plane)
        offset = BOB_HALF_SIZE + object_radius
        mount = strike_point - np.array([offset * u[0], offset * u[1],
                                         PENDULUM_PIVOT_HEIGHT - PENDULUM_LENGTH])
        return Placement(mount, controls.pendulum_plane - math.pi / 2, controls.pendulum_release)
    held = strike_point + np.array([0.0, 0.0, object_radius + HELD_ABOVE_CLEARANCE])
    return place_on_surface(kind, held, controls)

