"""The agents' API: what a perception system and a tool catalog give an agent, and how to read it.

:class:`TaskDescription` holds the scene's geometry, the slots (with where each surface slot stands:
:class:`FixedPlace` or :class:`PolarPlace`), the tool catalog with nominal variant parameters, the
controls (names, units, bounds), the goal's shape and distribution, the object's nominal model and
how a trial releases it (:class:`Release`); docs/tasks.md section 1.8 lists it all. It holds nothing an agent could not know: the contact model (how pair parameters are
formed and calibrated), the true parameters of a trial and the MuJoCo model are not in it.

Everything an agent or the env derives from it is reached from here, once:

* :class:`ControlLayout` (``description.layout``; defined in :mod:`phyplan_envs.control_layout`,
  the module that owns the layout): which entry of the controls vector is which (a block per slot,
  then the extras), the controls a construction uses, and the linear maps between physical units
  and the unit cube or [-1, 1];
* :class:`ConstructionSpace` (``description.constructions``): the ``tools`` entry of an action, its
  option counts, the rule that one tool cannot be in two slots, enumeration and sampling;
* :func:`parse_action`: a user's action checked against the description;
* :func:`reward`: the task reward, for numpy arrays and torch tensors alike;
* :class:`TrialStatus`: how a trial ended (``info["event"]``);
* :class:`Tolerances` (``description.tolerances``): what the robot's, the camera's and the
  materials' datasheets declare about the setting (spreads, never a context's draws).
"""
from __future__ import annotations

import dataclasses
import enum
import functools
import itertools
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from phyplan_envs import catalog, tools
from phyplan_envs.builder import Fixture
from phyplan_envs.catalog import Material, ToolKind, ToolVariant, options_of_kind
from phyplan_envs.control_layout import Control, ControlLayout
from phyplan_envs.task import (FixedPlace, Goal, MaterialChoice, MovingObject, PolarPlace, Release, Slot, SlotPlacement,
                               Task)

# The types a TaskDescription is made of are part of the agents' API: import them from here.
__all__ = ["ConstructionSpace", "Control", "ControlLayout", "ExecutionTolerance", "FixedPlace", "Fixture", "Goal",
           "Material", "MaterialChoice", "MovingObject", "ParsedAction", "PolarPlace", "Release", "Slot",
           "SlotPlacement", "TOOL_GEOMETRY", "TaskDescription", "Tolerances", "ToolKind", "ToolVariant", "TrialStatus",
           "options_of_kind", "parse_action", "reward"]

#: Tool geometry constants every agent may use (docs/tasks.md section 1.5).
TOOL_GEOMETRY: dict[str, dict[str, float]] = {
    "pendulum": {"pivot_height": tools.PENDULUM_PIVOT_HEIGHT, "length": tools.PENDULUM_LENGTH,
                 "bob_side": 2 * tools.BOB_HALF_SIZE},
    "wedge": {"incline_angle": 0.7853981633974483, "plate_side": 2 * tools.WEDGE_HALF_WIDTH,
              "plate_thickness": tools.WEDGE_PLATE_THICKNESS, "incline_half_span": tools.WEDGE_INCLINE_HALF_SPAN,
              "top_height": tools.WEDGE_TOP_HEIGHT},
    "bridge": {"deck_length": 2 * tools.BRIDGE_DECK_HALF_SIZE[0], "deck_width": 2 * tools.BRIDGE_DECK_HALF_SIZE[1],
               "deck_thickness": 2 * tools.BRIDGE_DECK_HALF_SIZE[2], "deck_top": tools.BRIDGE_DECK_TOP},
}

class TrialStatus(str, enum.Enum):
    """How a trial ended (``info["event"]``). A ``str``, so ``status == "goal"`` and JSON work.

    ``GOAL`` and ``FLOOR`` are the object's first contact with the goal box or the floor (airborne
    tasks end there; the others end on the floor too), ``REST`` that it came to rest, ``TIME_CAP``
    that the simulated time ran out. ``UNSTABLE`` and ``INVALID`` trials have no outcome: the
    simulation diverged, or the construction put one tool in two slots and nothing was simulated.
    Whether a trial succeeded is ``info["success"]`` (the outcome inside the goal square), which an
    object can reach while resting or after touching the box's wall.
    """

    GOAL = "goal"
    FLOOR = "floor"
    REST = "rest"
    TIME_CAP = "time_cap"
    UNSTABLE = "unstable"
    INVALID = "invalid"

    def __str__(self) -> str:
        return self.value

    def is_invalid(self) -> bool:
        """The action was rejected by the rules (one tool in two slots); nothing was simulated."""
        return self is TrialStatus.INVALID

    def has_outcome(self) -> bool:
        """The trial produced an outcome the reward and the success test may use."""
        return self not in (TrialStatus.UNSTABLE, TrialStatus.INVALID)


def reward(outcome, goal, start, epsilon: float = 0.0):
    """``R = 1 - ||p - g|| / ||s0 - g||`` over the last axis (xy), unclipped (negative beyond the start).

    Written with operators only, so it broadcasts over numpy arrays and torch tensors alike (and
    torch gradients flow through it); 1-D numpy inputs give a numpy float.

    :param outcome: the object's final xy ``p``, shape (..., 2).
    :param goal: the goal centre ``g``, shape (..., 2).
    :param start: the object's start ``s0`` (its xy), shape (..., 2).
    :param epsilon: added under the square root of the miss distance: a gradient-based optimiser
        passes a small one, since the gradient of ``||p - g||`` is undefined at ``p = g``.
    """
    miss = (((outcome - goal) ** 2).sum(-1) + epsilon) ** 0.5
    return 1.0 - miss / ((start - goal) ** 2).sum(-1) ** 0.5


@dataclasses.dataclass(frozen=True)
class ConstructionSpace:
    """The ``tools`` entry of a task's actions: a tool option per slot, then each material choice.

    Position ``p`` has ``option_counts[p]`` options. A tool option is one physical tool, so a
    non-empty option (not 0) may appear in only one slot; a construction that breaks this rule is
    in range but not valid (the env plays it as an invalid trial with R = 0).

    :param option_counts: the number of options of each position.
    :param n_slots: how many leading positions are slots (the same-tool-twice rule applies to them).
    :param names: a name per position for error messages (default ``position<p>``).
    """

    option_counts: tuple[int, ...]
    n_slots: int
    names: tuple[str, ...] = ()

    def __post_init__(self):
        counts = tuple(int(n) for n in self.option_counts)
        if not counts or min(counts) < 1:
            raise ValueError(f"every position needs at least one option, got {self.option_counts!r}")
        if not 0 <= self.n_slots <= len(counts):
            raise ValueError(f"n_slots must be in 0..{len(counts)}, got {self.n_slots!r}")
        names = tuple(self.names) or tuple(f"position{p}" for p in range(len(counts)))
        if len(names) != len(counts):
            raise ValueError(f"{len(counts)} positions need {len(counts)} names, got {self.names!r}")
        object.__setattr__(self, "option_counts", counts)
        object.__setattr__(self, "names", names)

    @property
    def n_positions(self) -> int:
        return len(self.option_counts)

    @property
    def width(self) -> int:
        """The most options any position has."""
        return max(self.option_counts)

    def check(self, construction, label: str = "construction") -> tuple[int, ...]:
        """``construction`` as a tuple of ints, once each entry is an integer option of its position.

        Raises ``ValueError`` naming the entry (``label[p] (name)``) otherwise. The same-tool-twice
        rule is not checked here (see :meth:`duplicate`): such a construction is a legal action.
        """
        values = np.asarray(construction)
        if values.shape != (self.n_positions,):
            raise ValueError(f"{label} must have shape ({self.n_positions},) (a tool option per slot, then a "
                             f"material choice index: {', '.join(self.names)}), got shape {values.shape}: "
                             f"{construction!r}")
        options = []
        for p, (value, count, name) in enumerate(zip(values.tolist(), self.option_counts, self.names)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    (isinstance(value, float) and not value.is_integer()):
                raise ValueError(f"{label}[{p}] ({name}) must be an integer, got {value!r}")
            if not 0 <= value < count:
                raise ValueError(f"{label}[{p}] ({name}) = {int(value)} is not an option (0..{count - 1})")
            options.append(int(value))
        return tuple(options)

    def duplicate(self, construction: Sequence[int]) -> int | None:
        """The first non-empty tool option used in two slots (an impossible construction), else None."""
        used = [int(o) for o in construction[:self.n_slots] if o != 0]
        return next((o for o in used if used.count(o) > 1), None)

    def has_duplicate(self, constructions) -> np.ndarray:
        """(...,) bool: whether each of ``constructions`` (..., P) uses a non-empty tool in two slots."""
        slots = np.asarray(constructions)[..., :self.n_slots]
        same = (slots[..., :, None] == slots[..., None, :]) & (slots[..., :, None] != 0)
        return (same & ~np.eye(self.n_slots, dtype=bool)).any(axis=(-2, -1))

    def is_valid(self, construction: Sequence[int]) -> bool:
        """In range and no tool in two slots."""
        try:
            self.check(construction)
        except ValueError:
            return False
        return self.duplicate(construction) is None

    def valid_options(self, partial: np.ndarray, position: int) -> np.ndarray:
        """(N, width) bool: the options that may fill ``position`` of each partial construction (N, P),
        whose positions before ``position`` are decided (a sequential builder's mask)."""
        partial = np.asarray(partial)
        valid = np.zeros((len(partial), self.width), dtype=bool)
        valid[:, :self.option_counts[position]] = True
        if position < self.n_slots:
            for earlier in range(position):
                taken = partial[:, earlier]
                rows = np.flatnonzero(taken > 0)
                valid[rows, taken[rows]] = False
        return valid

    def enumerate(self) -> np.ndarray:
        """Every valid construction, (M, P) int64, in lexicographic order (every task has 343 at most)."""
        every = np.array(list(itertools.product(*(range(n) for n in self.option_counts))), dtype=np.int64)
        return every[~self.has_duplicate(every)]

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """A uniformly random valid construction (int64)."""
        while True:
            construction = np.array([rng.integers(n) for n in self.option_counts], dtype=np.int64)
            if self.duplicate(construction) is None:
                return construction


@dataclasses.dataclass(frozen=True)
class ExecutionTolerance:
    """A datasheet's figure for one executed quantity: the standard deviations of its error.

    The error of a trial is the sum of a calibration error drawn once per context (the
    camera-to-robot calibration) and a repeatability error drawn afresh every trial.
    """

    calibration_sd: float
    repeatability_sd: float


EXACT_EXECUTION = ExecutionTolerance(0.0, 0.0)


@dataclasses.dataclass(frozen=True)
class Tolerances:
    """What the datasheets of the robot, the camera and the materials declare about the setting.

    These are spreads an agent may plan with (a robust plan, a prior over the materials), never
    what a context drew: the draws stay hidden (``info`` reports them, for evaluation only). The
    ideal setting declares zeros everywhere. ``docs/realistic.md`` gives the figures and where
    they come from.
    """

    #: Per entry of the controls vector, in its unit; a slot's polar angle (an extra in rad) errs by
    #: a tangential position error, so its figure is in m at the slot's distance.
    controls: tuple[ExecutionTolerance, ...] = ()
    #: x and y each (m) of a tool whose place is fixed (on the pillar, above the object, at an anchor).
    placement: ExecutionTolerance = EXACT_EXECUTION
    #: Each material's true friction is its catalog value times a factor within 1 +- this.
    friction_scale: float = 0.0
    #: Each material's true restitution is within +- this of its catalog value (clipped into [0, 1]).
    restitution_shift: float = 0.0
    #: Each pendulum bob's true mass is its catalog value times a factor within 1 +- this.
    bob_mass_scale: float = 0.0
    #: The goal and the object's start are estimates from the RGB-D workspace camera, not the truth.
    camera_perception: bool = False

    @property
    def exact(self) -> bool:
        """True when nothing is declared uncertain (the ideal setting)."""
        return self == Tolerances(controls=tuple(EXACT_EXECUTION for _ in self.controls))


@dataclasses.dataclass(frozen=True)
class TaskDescription:
    """Everything an agent may know about a task before its first trial."""

    name: str
    env_id: str
    summary: str
    object: MovingObject
    fixtures: tuple[Fixture, ...]
    slots: tuple[Slot, ...]
    tool_catalog: tuple[catalog.ToolVariant, ...]
    material_choices: tuple[MaterialChoice, ...]
    controls: tuple[Control, ...]
    goal: Goal
    airborne: bool
    reference_construction: tuple[int, ...]
    tool_geometry: dict[str, dict[str, float]]
    release: Release = Release("strike")  # how a trial sets the object moving
    tolerances: Tolerances = Tolerances()

    @property
    def control_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.controls)

    @functools.cached_property
    def layout(self) -> ControlLayout:
        """The layout of the controls vector."""
        return ControlLayout(self.controls, len(self.slots), tuple(v.kind for v in self.tool_catalog))

    @functools.cached_property
    def constructions(self) -> ConstructionSpace:
        """The ``tools`` entries of this task's actions."""
        return ConstructionSpace((len(self.tool_catalog),) * len(self.slots) +
                                 tuple(len(c.frictions) for c in self.material_choices), len(self.slots),
                                 tuple(s.name for s in self.slots) + tuple(c.name for c in self.material_choices))

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (for logs, LLM prompts, other languages)."""
        return dataclasses.asdict(self)


def describe(task: Task, fixtures: tuple[Fixture, ...]) -> TaskDescription:
    """The description of ``task`` whose compiled scene has ``fixtures``."""
    return TaskDescription(
        name=task.name, env_id=task.env_id, summary=task.summary, object=task.object, fixtures=fixtures,
        slots=task.slots, tool_catalog=catalog.TOOL_CATALOG, material_choices=task.material_choices,
        controls=task.controls, goal=task.goal, airborne=task.airborne,
        reference_construction=task.reference_construction, tool_geometry=TOOL_GEOMETRY, release=task.release,
    )


@dataclasses.dataclass(frozen=True)
class ParsedAction:
    """A checked action: tool options per slot, material choice indices, clipped controls."""

    tool_options: tuple[int, ...]
    material_indices: tuple[int, ...]
    controls: np.ndarray  # float64, within bounds
    clipped: dict[str, tuple[float, float]]  # control name -> (given, used)

    @property
    def construction(self) -> tuple[int, ...]:
        return self.tool_options + self.material_indices


def parse_action(description: TaskDescription, action: Any) -> ParsedAction:
    """Check ``action`` (``{"tools": ..., "controls": ...}``) against ``description``.

    Raises ``ValueError`` naming the offending entry for a missing key, a wrong shape, a
    non-integer or unknown tool option, or a NaN/inf control. Controls outside their bounds are
    clipped and reported in ``ParsedAction.clipped``. One tool in two slots is not an error here
    (the env plays it as an invalid trial).
    """
    name = description.name
    if not isinstance(action, Mapping) or set(action) != {"tools", "controls"}:
        keys = sorted(action) if isinstance(action, Mapping) else type(action).__name__
        raise ValueError(f"{name}: an action is a dict with keys 'tools' and 'controls', got {keys}")
    try:
        construction = description.constructions.check(action["tools"], "action['tools']")
    except ValueError as error:
        raise ValueError(f"{name}: {error}") from None
    specs = description.controls
    try:
        controls = np.asarray(action["controls"], dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name}: action['controls'] is not numeric: {error}") from None
    if controls.shape != (len(specs),):
        raise ValueError(f"{name}: action['controls'] must have shape ({len(specs)},), got {controls.shape}")
    bad = np.flatnonzero(~np.isfinite(controls))
    if bad.size:
        raise ValueError(f"{name}: action['controls'][{bad[0]}] ({specs[bad[0]].name}) is {controls[bad[0]]}")
    layout = description.layout
    used = np.clip(controls, layout.low, layout.high)
    # The space's bounds are float32: a value within float32 rounding of a bound is not reported.
    low32, high32 = layout.low.astype(np.float32).astype(float), layout.high.astype(np.float32).astype(float)
    outside = (controls < np.minimum(low32, layout.low)) | (controls > np.maximum(high32, layout.high))
    clipped = {specs[i].name: (float(controls[i]), float(used[i])) for i in np.flatnonzero(outside)}
    n_slots = description.constructions.n_slots
    return ParsedAction(construction[:n_slots], construction[n_slots:], used, clipped)
