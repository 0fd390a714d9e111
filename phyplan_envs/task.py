"""What a task is: data (object, fixtures, slots, controls, goal distribution) plus a little code.

A task subclasses :class:`Task`, fills in its class attributes (among them how the object is set
moving, :class:`Release`, and where each surface slot lies, :class:`FixedPlace` or :class:`PolarPlace`)
and implements two small methods (``build_fixtures``, ``sample_goal``). The generic
:class:`~phyplan_envs.env.PhyPlanEnv` does everything else, so adding a sixth task is one module plus
its ``phyplan.tasks`` entry point (in this package's ``setup.cfg`` or another package's metadata),
which registers its env id and renders its documentation page (``phyplan_envs/tasks/__init__.py``).
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import ClassVar, Literal, Union

import numpy as np

from phyplan_envs import catalog
from phyplan_envs.builder import SceneBuilder
from phyplan_envs.catalog import Material
from phyplan_envs.control_layout import Control, compose_controls


@dataclasses.dataclass(frozen=True)
class FixedPlace:
    """A surface slot whose base point is fixed: ``point`` (x, y, surface z)."""

    point: tuple[float, float, float]

    @property
    def height(self) -> float:
        """z of the surface the slot's tool stands on."""
        return self.point[2]

    def anchor(self, extras: Mapping[str, float]) -> np.ndarray:
        return np.array(self.point, dtype=float)

    def controls_at(self, xy: np.ndarray, extras: Mapping[str, Control]) -> dict[str, float]:
        return {}


@dataclasses.dataclass(frozen=True)
class PolarPlace:
    """A surface slot at polar (radius, angle) about the origin, on the surface at ``height``.

    ``radius`` and ``angle`` are each a constant (m, rad) or the name of the extra control that sets
    it; ``opposite`` puts the point on the far side of the origin, at angle + pi (Bridge's gap slot:
    (-r cos alpha, -r sin alpha)).
    """

    radius: float | str
    angle: float | str
    height: float = 0.0
    opposite: bool = False

    def controls(self) -> tuple[str, ...]:
        """The names of the extra controls that place the slot."""
        return tuple(v for v in (self.radius, self.angle) if isinstance(v, str))

    def anchor(self, extras: Mapping[str, float]) -> np.ndarray:
        radius, angle = (extras[v] if isinstance(v, str) else v for v in (self.radius, self.angle))
        sign = -1.0 if self.opposite else 1.0
        return np.array([sign * radius * math.cos(angle), sign * radius * math.sin(angle), self.height])

    def controls_at(self, xy: np.ndarray, extras: Mapping[str, Control]) -> dict[str, float]:
        """The extra controls that put the anchor at (or nearest to) floor point ``xy``: each within its bounds,
        the angle taken nearest its range (mod 2 pi)."""
        sign = -1.0 if self.opposite else 1.0
        x, y = sign * float(xy[0]), sign * float(xy[1])
        placed = {}
        if isinstance(self.radius, str):
            bounds = extras[self.radius]
            placed[self.radius] = float(np.clip(math.hypot(x, y), bounds.low, bounds.high))
        if isinstance(self.angle, str):
            bounds = extras[self.angle]
            # The turn of the angle nearest the range: within pi of its centre.
            centre, angle = 0.5 * (bounds.low + bounds.high), math.atan2(y, x)
            if angle < centre - math.pi:
                angle += 2 * math.pi
            elif angle >= centre + math.pi:
                angle -= 2 * math.pi
            placed[self.angle] = float(np.clip(angle, bounds.low, bounds.high))
        return placed


SlotPlacement = Union[FixedPlace, PolarPlace]


@dataclasses.dataclass(frozen=True)
class Slot:
    """A place a tool can go.

    ``striker`` slots are above the object at rest (a pendulum there strikes it; a wedge or bridge
    is held above it, out of reach); ``surface`` slots stand on a surface, where ``placement`` says.
    """

    name: str
    kind: Literal["striker", "surface"]
    description: str
    placement: SlotPlacement | None = None  # surface slots only

    def __post_init__(self):
        if (self.kind == "surface") != (self.placement is not None):
            raise ValueError(f"slot {self.name!r}: a {self.kind} slot {'needs' if self.kind == 'surface' else 'has no'}"
                             f" placement, got {self.placement!r}")


@dataclasses.dataclass(frozen=True)
class Release:
    """How a trial sets the object moving: ``strike`` (the pendulum of the striker slot hits it where
    it rests) or ``drop`` (it falls from rest at ``object.start``'s xy, its centre at the height the
    extra control ``height_control`` sets)."""

    kind: Literal["strike", "drop"]
    height_control: str = ""

    def __post_init__(self):
        if self.kind not in ("strike", "drop") or (self.kind == "drop") != bool(self.height_control):
            raise ValueError(f"a release is 'strike', or 'drop' with its height control, got {self!r}")


@dataclasses.dataclass(frozen=True)
class MovingObject:
    """The ball or the puck the robot must put in the goal."""

    kind: Literal["ball", "puck"]
    radius: float
    half_height: float  # the ball's radius, or half the puck's height
    mass: float
    material: Material
    start: tuple[float, float, float]  # centre at rest before a trial

    def at(self, start: tuple[float, float, float]) -> "MovingObject":
        """The same object resting at ``start``."""
        return dataclasses.replace(self, start=start)


#: The benchmark's two objects (docs/tasks.md section 1.6), at the origin; a task puts one at its start.
STANDARD_BALL = MovingObject("ball", 0.02, 0.02, 1.0, catalog.BALL, (0.0, 0.0, 0.0))
STANDARD_PUCK = MovingObject("puck", 0.02, 0.01, 1.0, catalog.PUCK, (0.0, 0.0, 0.0))


@dataclasses.dataclass(frozen=True)
class MaterialChoice:
    """An extra discrete choice that sets the friction of one fixture (Slide's table)."""

    name: str
    fixture: str
    frictions: tuple[float, ...]
    description: str


@dataclasses.dataclass(frozen=True)
class Goal:
    """How the goal looks and where its square lies (success: |dx|, |dy| <= half_size)."""

    kind: Literal["box", "marker"]  # an open box on the floor, or a flat visual square
    height: float  # z of the surface the goal lies on
    half_size: float = 0.05
    sampler: str = ""  # the distribution, in words
    wall_height: float = 0.0  # a box's walls (a marker has none), outside the square
    wall_half_thickness: float = 0.0

    def __post_init__(self):
        if (self.kind == "box") != (self.wall_height > 0 and self.wall_half_thickness > 0):
            raise ValueError(f"a {self.kind!r} goal has walls only if it is a box: wall_height={self.wall_height}, "
                             f"wall_half_thickness={self.wall_half_thickness}")

    @classmethod
    def open_box(cls, height: float, sampler: str) -> "Goal":
        """The open goal box of Launch and Bounce: 0.1 x 0.1 inside, 0.02-high, 5 mm thick walls."""
        return cls("box", height, sampler=sampler, wall_height=0.02, wall_half_thickness=0.0025)


@dataclasses.dataclass(frozen=True)
class CameraPlacement:
    """Where a task's fixed RGB-D workspace camera stands, what it looks at and its sensor format.

    The camera looks from ``position`` at ``target`` with the image's up direction towards +z; the
    defaults are those of a common 640 x 480 structured-light / stereo depth camera.
    """

    position: tuple[float, float, float]
    target: tuple[float, float, float]
    fovy: float = 50.0  # vertical field of view, degrees
    width: int = 640
    height: int = 480


class TaskType(type):
    """The type of task classes: ``dir(TaskClass)`` leaves out the task data (``Task``'s annotated attributes).

    A task class is a documentation page (``help(phyplan_envs.tasks.Bridge)``), and pydoc appends
    every public class attribute to it as ``name = repr`` cut to 70 characters, so the page would end
    in a list of truncated reprs of what the page already describes. pydoc finds the attributes
    through ``dir``; they stay readable (``Bridge.goal``, ``Bridge().goal``), and ``dir`` of a task
    instance still lists them.
    """

    def __dir__(cls) -> list[str]:
        return [name for name in super().__dir__() if name not in Task.__annotations__]


class Task(metaclass=TaskType):
    """Base class of the five tasks; see each subclass's docstring for its documentation page.

    A subclass docstring is a page with markers (``{action_space_table}``, ``{tool_table}``, ...)
    where the tables go; ``phyplan_envs.tasks`` fills them in from the task's description
    (``docs_tables.render_pages``) once the classes exist, so the documentation cannot drift from
    the spaces.
    """

    name: ClassVar[str]
    version: ClassVar[int] = 0
    summary: ClassVar[str]
    object: ClassVar[MovingObject]
    airborne: ClassVar[bool]  # terminal event: first floor/goal contact (else: rest or floor)
    slots: ClassVar[tuple[Slot, ...]]
    #: How a trial sets the object moving.
    release: ClassVar[Release] = Release("strike")
    material_choices: ClassVar[tuple[MaterialChoice, ...]] = ()
    extra_controls: ClassVar[tuple[Control, ...]] = ()
    goal: ClassVar[Goal]
    #: The construction (tool options, then material choices) the control-only baselines get; ``None``:
    #: the oracle search's, found when the task is first made by name (``phyplan_envs.analysis.reference``).
    reference_construction: ClassVar[tuple[int, ...] | None] = None
    #: Free-camera settings for rendering: lookat, distance, azimuth, elevation.
    camera: ClassVar[dict]
    #: The fixed RGB-D camera that ``perception="camera"`` estimates the goal and object start from.
    workspace_camera: ClassVar[CameraPlacement]
    #: A held-out task (docs/tasks.md section 11) is registered, simulated and documented like any
    #: other, but no agent runs on it unless asked for by name or with ``--task held-out``: "all
    #: tasks" (``phyplan_envs.TASK_NAMES``, ``--task all``, the quick preset) leaves it out, so that
    #: agents can be tuned blind to it until the frozen rerun.
    held_out: ClassVar[bool] = False

    @property
    def env_id(self) -> str:
        """The registered Gymnasium id, ``phyplan/<name>-v<version>``."""
        return f"phyplan/{self.name}-v{self.version}"

    @property
    def controls(self) -> tuple[Control, ...]:
        """Every entry of the controls vector: four per slot, then the task's extra controls."""
        return compose_controls((slot.name for slot in self.slots), self.extra_controls)

    def build_fixtures(self, scene: SceneBuilder) -> None:
        """Add the task's fixed bodies (pillar, tables, platform) to the scene."""
        raise NotImplementedError

    def sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        """Sample a goal centre (x, y) from the task's context distribution."""
        raise NotImplementedError

    def slot_anchor(self, slot_index: int, extras: Mapping[str, float]) -> np.ndarray:
        """Base point (x, y, surface z) of a ``surface`` slot, given the extra controls (its ``placement``)."""
        slot = self.slots[slot_index]
        if slot.placement is None:
            raise ValueError(f"{self.name}: slot {slot.name} is a {slot.kind} slot, placed by the object, "
                             "not at an anchor")
        return slot.placement.anchor(extras)

    def placement_at(self, slot_index: int, xy: np.ndarray) -> dict[str, float]:
        """The extra controls that put ``slot_index``'s anchor at (or nearest to) floor point ``xy``.

        The inverse of :meth:`slot_anchor` for slots placed by extra controls; ``{}`` for slots with a
        fixed place. The oracle search uses it to put a tool where the object would otherwise land.
        """
        placement = self.slots[slot_index].placement
        return {} if placement is None else placement.controls_at(xy, {c.name: c for c in self.extra_controls})

    def object_start(self, extras: Mapping[str, float]) -> np.ndarray:
        """The object's centre when it is released (a drop: at the height its control sets)."""
        start = np.array(self.object.start, dtype=float)
        if self.release.kind == "drop":
            start[2] = extras[self.release.height_control]
        return start


def polar_goal(rng: np.random.Generator, angle_range: tuple[float, float],
               distance_range: tuple[float, float]) -> np.ndarray:
    """g = (-d sin a, -d cos a) with a and d uniform: the goal law shared by four tasks."""
    a = rng.uniform(*angle_range)
    d = rng.uniform(*distance_range)
    return np.array([-d * math.sin(a), -d * math.cos(a)])
