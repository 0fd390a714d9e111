"""The paper's non-ideal setting: which parts are on, and every random draw they make per context.

A :class:`RealismConfig` says how far a scene is from ideal: how the agent perceives it
(``perception``), how much the robot's execution errs (``actuation_noise``, a scale: 0 off, 1 the
defaults below) and how far the true materials are from the catalog (``physics_variation``, a
scale too). :func:`resolve_setting` turns the env's ``setting`` switch and its per-part overrides
into one. ``docs/realistic.md`` justifies the default magnitudes.

Randomness is per *context*, never per agent behaviour: :class:`ContextSeeds` splits one context's
seed (a child of ``seeding.env_context_root``) into independent streams (the physics draw, the
systematic actuation offsets, the camera and one stream per trial index), so trial k's execution
error is the same whatever was tried before it.
"""
from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np

from phyplan_envs import catalog, contacts
from phyplan_envs.catalog import Material, ToolKind
from phyplan_envs.description import ExecutionTolerance, Tolerances

if TYPE_CHECKING:  # the scene module compiles MuJoCo models; only its type is needed here
    from phyplan_envs.control_layout import ControlLayout
    from phyplan_envs.scene import CompiledScene

PERCEPTIONS = ("exact", "camera")


def _scale(name: str, value: object) -> float:
    """A non-negative finite float, or ``ValueError`` naming ``name`` and ``value``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a number (0 off, 1 the default magnitude), got {value!r}")
    number = float(value)
    if not math.isfinite(number) or number < 0:
        raise ValueError(f"{name} must be finite and >= 0 (0 off, 1 the default magnitude), got {value!r}")
    return number


@dataclasses.dataclass(frozen=True)
class RealismConfig:
    """How far a scene is from ideal; every part is validated on construction.

    :param perception: ``"exact"`` (the agent is given the true goal and object start) or
        ``"camera"`` (they are estimated from a rendered RGB-D image).
    :param actuation_noise: scale of the execution error (0: none, 1: the documented defaults).
    :param physics_variation: scale of the per-context material draw (0: catalog values, 1: defaults).
    """

    perception: str = "exact"
    actuation_noise: float = 0.0
    physics_variation: float = 0.0

    def __post_init__(self):
        if self.perception not in PERCEPTIONS:
            raise ValueError(f"unknown perception {self.perception!r}; choose one of {PERCEPTIONS}")
        for name in ("actuation_noise", "physics_variation"):
            object.__setattr__(self, name, _scale(name, getattr(self, name)))

    @property
    def ideal(self) -> bool:
        """True when every part is off: the env then behaves exactly as without realism."""
        return self.perception == "exact" and self.actuation_noise == 0.0 and self.physics_variation == 0.0


SETTINGS: dict[str, RealismConfig] = {
    "ideal": RealismConfig("exact", 0.0, 0.0),
    "realistic": RealismConfig("camera", 1.0, 1.0),
}


def resolve_setting(setting: str, perception: str | None = None, actuation_noise: float | None = None,
                    physics_variation: float | None = None) -> RealismConfig:
    """The configuration of ``setting`` ("ideal" or "realistic") with the given parts overridden.

    ``None`` keeps the setting's value for that part. Raises ``ValueError`` naming an unknown
    setting or perception, or a negative, NaN or non-numeric scale.
    """
    if not isinstance(setting, str) or setting not in SETTINGS:
        raise ValueError(f"unknown setting {setting!r}; choose one of {tuple(SETTINGS)}")
    base = SETTINGS[setting]
    return RealismConfig(
        perception=base.perception if perception is None else perception,
        actuation_noise=base.actuation_noise if actuation_noise is None else actuation_noise,
        physics_variation=base.physics_variation if physics_variation is None else physics_variation,
    )


# --- per-context seeds -------------------------------------------------------------------------
_PHYSICS_STREAM, _OFFSET_STREAM, _PERCEPTION_STREAM, _FIRST_TRIAL_STREAM = range(4)


@dataclasses.dataclass(frozen=True)
class ContextSeeds:
    """One context's seed, split into independent streams that do not depend on each other's use."""

    seed: np.random.SeedSequence

    def _stream(self, index: int) -> np.random.Generator:
        child = np.random.SeedSequence(self.seed.entropy, spawn_key=(*self.seed.spawn_key, index),
                                       pool_size=self.seed.pool_size)
        return np.random.default_rng(child)

    def physics(self) -> np.random.Generator:
        """The stream of the context's true materials."""
        return self._stream(_PHYSICS_STREAM)

    def offsets(self) -> np.random.Generator:
        """The stream of the context's systematic actuation offsets (calibration error)."""
        return self._stream(_OFFSET_STREAM)

    def perception(self) -> np.random.Generator:
        """The stream of the context's sensor noise."""
        return self._stream(_PERCEPTION_STREAM)

    def trial(self, index: int) -> np.random.Generator:
        """The stream of trial ``index``'s (0-based) fresh execution error."""
        return self._stream(_FIRST_TRIAL_STREAM + int(index))


# --- unknown physics ---------------------------------------------------------------------------
RESTITUTION_SPREAD = 0.08  # material restitution: nominal + U(-0.08, 0.08), clipped into [0, 1]
FRICTION_SPREAD = 0.2  # material friction: nominal x U(0.8, 1.2)
BOB_MASS_SPREAD = 0.05  # pendulum bob mass: nominal x U(0.95, 1.05)
MIN_MASS_FACTOR = 0.1  # a large scale cannot make a bob weightless


@dataclasses.dataclass(frozen=True)
class ScenePhysics:
    """The true materials of one context: the object, every surface it can touch, the bob masses.

    ``surfaces`` maps a contact source of the compiled scene (a fixture name, or a tool variant
    name such as ``"wedge_3"``: one physical tool whichever slot holds it) to its material;
    ``choice_frictions`` holds, per material choice, the true friction of each of its options.
    """

    object: Material
    surfaces: dict[str, Material]
    choice_frictions: tuple[tuple[float, ...], ...]
    bob_masses: dict[int, float]  # pendulum option -> kg

    def pair(self, surface: Material) -> tuple[float, float]:
        """(friction, restitution) of the object's pair with ``surface``: the contact model's means,
        the restitution clipped into the calibrated range."""
        low, high = contacts.RESTITUTION_RANGE
        restitution = contacts.pair_restitution(self.object.restitution, surface.restitution)
        return (contacts.pair_friction(surface.friction, self.object.friction),
                min(max(restitution, low), high))

    def tool(self, option: int) -> Material:
        """The true material of the tool variant ``option`` (not the empty option)."""
        return self.surfaces[catalog.tool_variant(option).name]


def nominal_physics(scene: CompiledScene) -> ScenePhysics:
    """The catalog's values: the physics of the ideal setting."""
    task = scene.task
    bobs = {v.option: v.bob_mass for v in catalog.TOOL_CATALOG if v.kind is ToolKind.PENDULUM}
    return ScenePhysics(task.object.material, dict(scene.surface_materials),
                        tuple(choice.frictions for choice in task.material_choices), bobs)


def draw_physics(scene: CompiledScene, rng: np.random.Generator, scale: float) -> ScenePhysics:
    """True materials around the nominal ones, ``scale`` times the default spreads.

    One standard uniform per quantity, drawn in a fixed order (object, surfaces by name, material
    choice options, pendulum options), so that the scale changes only how far each value moves.
    """
    nominal = nominal_physics(scene)

    def vary(material: Material) -> Material:
        u_friction, u_restitution = rng.uniform(-1.0, 1.0, size=2).tolist()
        return Material(material.friction * max(0.0, 1.0 + scale * FRICTION_SPREAD * u_friction),
                        min(max(material.restitution + scale * RESTITUTION_SPREAD * u_restitution, 0.0), 1.0))

    true_object = vary(nominal.object)
    surfaces = {name: vary(nominal.surfaces[name]) for name in sorted(nominal.surfaces)}
    choices = tuple(tuple(friction * max(0.0, 1.0 + scale * FRICTION_SPREAD * float(rng.uniform(-1.0, 1.0)))
                          for friction in frictions) for frictions in nominal.choice_frictions)
    bobs = {option: mass * max(MIN_MASS_FACTOR, 1.0 + scale * BOB_MASS_SPREAD * float(rng.uniform(-1.0, 1.0)))
            for option, mass in nominal.bob_masses.items()}
    return ScenePhysics(true_object, surfaces, choices, bobs)


# --- actuation noise ---------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class ErrorSpread:
    """Standard deviations of one executed quantity at scale 1: per context and per trial."""

    systematic: float
    per_trial: float


#: The default execution errors at ``actuation_noise=1`` (justified in docs/realistic.md).
YAW_ERROR = ErrorSpread(math.radians(0.75), math.radians(1.5))  # wedge/bridge yaw, pendulum plane
RELEASE_ERROR = ErrorSpread(math.radians(0.75), math.radians(1.0))  # pendulum release angle
POSITION_ERROR = ErrorSpread(0.003, 0.002)  # m: placement x and y each, slot-2 radius, drop height

#: The execution error of each tool control a slot carries, by its name in the slot's block
#: (``control_layout.TOOL_CONTROLS``).
TOOL_CONTROL_ERRORS: dict[str, ErrorSpread] = {"wedge_yaw": YAW_ERROR, "pendulum_plane": YAW_ERROR,
                                               "pendulum_release": RELEASE_ERROR, "bridge_yaw": YAW_ERROR}


def control_error(layout: ControlLayout, index: int) -> ErrorSpread:
    """The execution error of control ``index``: its tool control's, or a position's for an extra.

    The extra controls are positions: a drop height or a slot's placement in m, or a slot's polar
    angle in rad, whose position error :class:`Actuation` turns into radians at the slot's distance.
    """
    owner = layout.tool_control(index)
    if owner is not None:
        name = owner[1].name
        if name not in TOOL_CONTROL_ERRORS:
            raise ValueError(f"tool control {name!r} has no actuation error model; add it to "
                             "realism.TOOL_CONTROL_ERRORS")
        return TOOL_CONTROL_ERRORS[name]
    control = layout.controls[index]
    if control.unit not in ("m", "rad"):
        raise ValueError(f"extra control {control.name!r} in {control.unit!r} has no actuation error model: "
                         "extra controls are positions in m or placement angles in rad")
    return POSITION_ERROR


def declared_tolerances(config: RealismConfig, layout: ControlLayout) -> Tolerances:
    """What the datasheets declare in a setting: the spreads of the draws below at its scales.

    An agent reads these from ``TaskDescription.tolerances``; the draws themselves stay hidden.
    """
    actuation, variation = config.actuation_noise, config.physics_variation

    def scaled(spread: ErrorSpread) -> ExecutionTolerance:
        return ExecutionTolerance(actuation * spread.systematic, actuation * spread.per_trial)

    return Tolerances(
        controls=tuple(scaled(control_error(layout, index)) for index in range(len(layout.controls))),
        placement=scaled(POSITION_ERROR), friction_scale=variation * FRICTION_SPREAD,
        restitution_shift=variation * RESTITUTION_SPREAD, bob_mass_scale=variation * BOB_MASS_SPREAD,
        camera_perception=config.perception == "camera")


def _placed_slot(placed_by: list[set[str]], control: str) -> int:
    """The slot whose place the extra control ``control`` sets (``placed_by``: each slot's, from
    ``Task.placement_at``)."""
    for slot_index, controls in enumerate(placed_by):
        if control in controls:
            return slot_index
    raise ValueError(f"extra control {control!r} is an angle but places no slot; it has no actuation error model")


class Actuation:
    """What the robot executes when told a trial's controls, in one context.

    Every control gets ``scale * (offset + error)``: a systematic offset drawn once per context and
    a fresh error per trial, both Gaussian. A tool in a slot with a fixed place (on the pillar,
    above the object, at Bounce's origin) is also misplaced in x and y; a slot placed by controls
    (slot 2 at a radius and an angle) is misplaced through them, the angle's error being a
    tangential position error at the slot's distance. Full-turn yaws wrap; the rest are clipped
    into their bounds.
    """

    def __init__(self, scene: CompiledScene, layout: ControlLayout, seeds: ContextSeeds, scale: float):
        task = scene.task
        self._task, self._layout, self._scale, self._seeds = task, layout, scale, seeds
        spreads = [control_error(layout, index) for index in range(len(layout.controls))]
        self._systematic = np.array([s.systematic for s in spreads])
        self._per_trial = np.array([s.per_trial for s in spreads])
        self._low, self._high = layout.low, layout.high
        self._wraps = np.isclose(self._high - self._low, 2 * math.pi)
        placed_by = [set(task.placement_at(i, np.ones(2))) for i in range(len(task.slots))]
        # Slot-angle controls (extras in rad) and the slot they place, whose distance scales their error.
        self._angle_slots = {index: _placed_slot(placed_by, layout.names[index]) for index in layout.extra_indices
                             if layout.controls[index].unit == "rad"}
        self._fixed_place = np.array([not controls for controls in placed_by])
        rng = seeds.offsets()
        self.control_offsets = rng.standard_normal(len(layout.names))
        self.placement_offsets = rng.standard_normal((len(task.slots), 2))

    def _angle_radius(self, commanded: np.ndarray) -> np.ndarray:
        """Per control: the distance that turns a slot angle's position error into radians (else 1)."""
        extras = self._layout.extras(commanded)
        radius = np.ones(len(commanded))
        for index, slot in self._angle_slots.items():
            radius[index] = float(np.linalg.norm(self._task.slot_anchor(slot, extras)[:2]))
        return radius

    def execute(self, commanded: np.ndarray, trial: int) -> tuple[np.ndarray, np.ndarray]:
        """(executed controls, placement offsets (n_slots, 2) in m) of trial ``trial`` (0-based)."""
        rng = self._seeds.trial(trial)
        control_noise = rng.standard_normal(len(commanded))
        placement_noise = rng.standard_normal(self.placement_offsets.shape)
        error = self._scale * (self._systematic * self.control_offsets + self._per_trial * control_noise)
        executed = commanded + error / self._angle_radius(commanded)
        span = self._high - self._low
        executed = np.where(self._wraps, self._low + np.mod(executed - self._low, span),
                            np.clip(executed, self._low, self._high))
        placement = self._scale * (POSITION_ERROR.systematic * self.placement_offsets
                                   + POSITION_ERROR.per_trial * placement_noise)
        return executed, placement * self._fixed_place[:, None]
