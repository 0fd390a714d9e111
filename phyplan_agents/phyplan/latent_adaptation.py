"""PhyPlan-LatentAdapt: PhyPlan-ModelAdapt on the proxy of the context's *inferred* physics.

ModelAdapt (:mod:`~phyplan_agents.phyplan.model_adaptation`) corrects the proxy's landings by a
shift plus a local GP of the offsets ``p_real - p_proxy``. That is the right model of an execution
bias or a perception error, which move every landing alike, but not of a material mismatch: on
Slide a higher friction shortens a slide in proportion to its length, so the offset grows as the
agent aims further and a shift learnt at one aim under-corrects at the next. The paper's PINNs take
the physical parameters as inputs (its latent-parameter mode, Fig. 10b), so the proxy can be asked
what a *different* physics predicts instead.

Here a context's latent physics is two numbers: a friction scale ``s`` that multiplies every
material friction the description carries and a restitution shift ``d`` added to every material
restitution (:func:`with_latent_physics`). The description declares how far the materials may be
from the catalog (``TaskDescription.tolerances``: in the realistic setting each friction within
nominal x (1 +- 0.2), each restitution within nominal +- 0.08, the datasheets' figures); a contact
pair takes the mean of its two materials, so one common ``(s, d)`` is the pair-level summary of
the materials a context drew. After each real trial, :class:`LatentPhysicsInference` takes the MAP
``(s, d)`` on a grid (:class:`LatentPhysicsPrior`: by default s in 9 values over [0.75, 1.25] and
d in 5 values over [-0.1, 0.1], the realism spreads with some margin for what else a latent
absorbs) of

    sum over x and y of  r^T C^-1 r / 2   +   (s - 1)^2 / (2 sd_s^2)  +  d^2 / (2 sd_d^2),

where ``r`` holds the context's residuals ``p_real - p_proxy(action; s, d)`` (at the commanded
actions, as ``observe`` gets them) and ``C = shift^2 11^T + (local^2 + noise^2) I`` is ModelAdapt's
:class:`~phyplan_agents.phyplan.model_adaptation.OffsetPrior` of those residuals with its constant
shift shared by the context's trials: a systematic execution bias moves every trial alike, so it
must not count as n independent pieces of evidence for a friction change. A trial that lands
farther than ModelAdapt's ``mode_switch`` (25 cm) from every grid point's prediction (the puck fell
off the table) is another outcome, not physics, and is left out. The prior's standard
deviations are those of uniforms over the declared ranges (range / sqrt(3)), so with no
informative trial the MAP is the nominal physics, and where the description declares the materials
exact (the ideal setting) the physics stays nominal and the agent is ModelAdapt. The proxies of the grid are built once per task (a proxy is tensors
computed from a description plus the shared PINN skills) and reused by every context.

:class:`PhyPlanLatentAdaptAgent` is ModelAdapt whose base proxy is the proxy of the MAP physics:
after each trial it infers ``(s, d)`` from all the context's trials, swaps the base proxy and refits
ModelAdapt's outcome correction to the residuals against it (the execution bias and the perception
error are not physics, and remain the correction's to learn), then replans as ModelAdapt does (the
construction played and the candidates not tried yet). Its settings are ModelAdapt's plus the grid
(:class:`LatentAdaptConfig`), so result files record and hash them. With ``per_material`` the
physics is one ``(s, d)`` per material the context's trials touched (:class:`PerMaterialInference`),
since the realistic setting draws each material independently; otherwise one scale and one shift
stand for all of them. What it does not model: the pendulum bob masses (nominal x U(0.95, 1.05)),
and the proxy's own errors, which the latent may absorb.
See ``docs/phyplan.md``, "PhyPlan-LatentAdapt".
"""
from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from phyplan_agents.common.checks import check_numbers
from phyplan_agents.eval.protocol import Action, Diagnostic, Observation
from phyplan_agents.phyplan.agent import RobustPlanning
from phyplan_agents.phyplan.model_adaptation import ModelAdaptConfig, OffsetPrior, OutcomeCorrectedProxy, \
    PhyPlanModelAdaptAgent
from phyplan_agents.phyplan.proxy import Proxy, make_proxy
from phyplan_envs.description import Material, TaskDescription, Tolerances, ToolKind

Physics = tuple[float, float]  # (friction scale s, restitution shift d)
NOMINAL: Physics = (1.0, 0.0)


#: A material of the scene, named by where the description carries it: ``"object"``,
#: ``"fixture:<name>"`` (every fixture of that name), ``"tool:<variant name>"`` (one catalog entry,
#: whichever slot holds it) or ``"choice:<choice index>:<option index>"`` (a material choice's option).
MaterialKey = str
#: Per-material latent physics: the (key, (s, d)) pairs of the materials off nominal, sorted by key.
MaterialPhysics = tuple[tuple[MaterialKey, Physics], ...]
OBJECT = "object"


def material_keys(description: TaskDescription) -> tuple[MaterialKey, ...]:
    """Every material of the description (:data:`MaterialKey`), in a fixed order."""
    return (OBJECT, *dict.fromkeys(f"fixture:{f.name}" for f in description.fixtures),
            *(f"tool:{v.name}" for v in description.tool_catalog),
            *(f"choice:{i}:{j}" for i, c in enumerate(description.material_choices) for j in range(len(c.frictions))))


def _check_physics(physics: Physics) -> None:
    friction_scale, restitution_shift = physics
    if not (math.isfinite(friction_scale) and friction_scale >= 0):
        raise ValueError(f"a friction scale is a finite number >= 0, got {friction_scale!r}")
    if not math.isfinite(restitution_shift):
        raise ValueError(f"a restitution shift is a finite number, got {restitution_shift!r}")


def with_material_physics(description: TaskDescription, physics: dict[MaterialKey, Physics]) -> TaskDescription:
    """``description`` with each listed material's friction times its ``s`` and its restitution plus
    its ``d`` (clipped into [0, 1]; a material choice's option: the friction only); the materials
    not listed stay nominal, and ``description`` is unchanged. Raises ``ValueError`` naming a key the
    description does not carry or a bad value."""
    unknown = set(physics) - set(material_keys(description))
    if unknown:
        raise ValueError(f"no such material in {description.name}'s description: {sorted(unknown)}")
    for value in physics.values():
        _check_physics(value)

    def material(key: MaterialKey, m: Material) -> Material:
        s, d = physics.get(key, NOMINAL)
        return Material(m.friction * s, min(max(m.restitution + d, 0.0), 1.0))

    return dataclasses.replace(
        description,
        object=dataclasses.replace(description.object, material=material(OBJECT, description.object.material)),
        fixtures=tuple(dataclasses.replace(f, material=material(f"fixture:{f.name}", f.material))
                       for f in description.fixtures),
        tool_catalog=tuple(dataclasses.replace(v, material=material(f"tool:{v.name}", v.material))
                           for v in description.tool_catalog),
        material_choices=tuple(dataclasses.replace(c, frictions=tuple(
            f * physics.get(f"choice:{i}:{j}", NOMINAL)[0] for j, f in enumerate(c.frictions)))
            for i, c in enumerate(description.material_choices)))


def with_latent_physics(description: TaskDescription, friction_scale: float,
                        restitution_shift: float) -> TaskDescription:
    """``description`` with every material friction times ``friction_scale`` and every material
    restitution plus ``restitution_shift`` (clipped into [0, 1]): the object's, the fixtures', the
    tool catalog's and the material choices' options (frictions only). ``description`` is unchanged."""
    _check_physics((friction_scale, restitution_shift))
    return with_material_physics(description, dict.fromkeys(material_keys(description),
                                                            (friction_scale, restitution_shift)))


def trial_materials(description: TaskDescription, tools: np.ndarray) -> tuple[MaterialKey, ...]:
    """The materials the trials ``tools`` (n, n_tools) can touch: the object, every fixture, the
    tools they placed and the material-choice options they picked."""
    n_slots = len(description.slots)
    names = {v.option: v.name for v in description.tool_catalog if v.kind is not ToolKind.EMPTY}
    tools = np.asarray(tools, dtype=int).reshape(len(tools), -1)
    placed = {f"tool:{names[o]}" for o in np.unique(tools[:, :n_slots]) if int(o) in names}
    picked = {f"choice:{i}:{j}" for i in range(tools.shape[1] - n_slots) for j in np.unique(tools[:, n_slots + i])}
    return tuple(k for k in material_keys(description) if k == OBJECT or k.startswith("fixture:") or k in placed
                 or k in picked)


def _grid(name: str, values: tuple[float, ...], nominal: float, low: float) -> None:
    """Check one axis of the grid: finite numbers > ``low``, without repeats, the nominal among them."""
    if not values or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > low
                             for v in values):
        raise ValueError(f"LatentPhysicsPrior.{name} must be finite numbers > {low}, got {values!r}")
    if len(set(values)) != len(values) or nominal not in values:
        raise ValueError(f"LatentPhysicsPrior.{name} must hold distinct values including the nominal {nominal}, "
                         f"got {values!r}")


@dataclasses.dataclass(frozen=True)
class LatentPhysicsPrior:
    """The grid of latent physics and its Gaussian prior (matched to the declared material ranges).

    :param friction_scales: the values of ``s``; must include 1 (the nominal physics).
    :param restitution_shifts: the values of ``d``; must include 0.
    :param friction_sd: the prior's standard deviation of ``s`` around 1; ``None``: that of a uniform
        over the description's declared range (``tolerances.friction_scale`` / sqrt(3); realistic:
        U(0.8, 1.2), 0.2 / sqrt(3)); 0 keeps ``s`` at 1.
    :param restitution_sd: the prior's standard deviation of ``d`` around 0; ``None``: from
        ``tolerances.restitution_shift`` likewise (realistic: U(-0.08, 0.08), 0.08 / sqrt(3)).
    """

    friction_scales: tuple[float, ...] = tuple(round(float(s), 4) for s in np.linspace(0.75, 1.25, 9))
    restitution_shifts: tuple[float, ...] = tuple(round(float(d), 4) for d in np.linspace(-0.1, 0.1, 5))
    friction_sd: float | None = None
    restitution_sd: float | None = None

    def __post_init__(self):
        _grid("friction_scales", tuple(self.friction_scales), NOMINAL[0], 0.0)
        _grid("restitution_shifts", tuple(self.restitution_shifts), NOMINAL[1], -1.0)
        check_numbers(self, non_negative=("friction_sd", "restitution_sd"), finite=("friction_sd", "restitution_sd"))

    def declared_by(self, tolerances: Tolerances) -> "LatentPhysicsPrior":
        """This prior with every ``None`` standard deviation taken from the description's declared ranges."""
        uniform_sd = 1.0 / math.sqrt(3.0)  # a uniform over (-w, w) has standard deviation w / sqrt(3)
        return dataclasses.replace(
            self,
            friction_sd=tolerances.friction_scale * uniform_sd if self.friction_sd is None else self.friction_sd,
            restitution_sd=(tolerances.restitution_shift * uniform_sd if self.restitution_sd is None
                            else self.restitution_sd))

    @property
    def points(self) -> list[Physics]:
        """Every (s, d) of the grid."""
        return [(s, d) for s in self.friction_scales for d in self.restitution_shifts]

    def penalty(self, physics: Physics) -> float:
        """The prior's negative log density of ``physics`` (up to a constant); infinite off nominal
        where a standard deviation is 0. Needs the standard deviations (:meth:`declared_by`)."""
        if self.friction_sd is None or self.restitution_sd is None:
            raise ValueError("the prior's standard deviations are unset: take them from the task's "
                             "tolerances with declared_by() first")
        return _gaussian_penalty(physics[0] - NOMINAL[0], self.friction_sd) + \
            _gaussian_penalty(physics[1] - NOMINAL[1], self.restitution_sd)


def _gaussian_penalty(deviation: float, sd: float) -> float:
    if sd == 0.0:
        return 0.0 if deviation == 0.0 else math.inf
    return 0.5 * (deviation / sd) ** 2


class LatentPhysicsInference:
    """The MAP latent physics of a context's trials, for one task, on the proxies of a grid.

    The proxies are built on first use, from the nominal proxy's description and its skills (no
    PINN is loaded again), and kept for every later context of the task.

    :param proxy: the task's nominal proxy.
    :param latent: the grid and its prior (unset spreads: the proxy description's declared ranges).
    :param offsets: the prior of the residual landing offsets (ModelAdapt's).
    """

    def __init__(self, proxy: Proxy, latent: LatentPhysicsPrior = LatentPhysicsPrior(),
                 offsets: OffsetPrior = OffsetPrior()):
        # The prior's unset spreads come from the ranges the task's description declares.
        self.nominal, self.latent, self.offsets = proxy, latent.declared_by(proxy.description.tolerances), offsets
        self._proxies: dict[Physics, Proxy] = {}
        #: Wall-clock seconds of each :meth:`infer` call (the cost the docs report).
        self.seconds: list[float] = []

    @property
    def calls(self) -> int:
        """Proxy calls made by the grid's proxies."""
        return sum(proxy.calls for proxy in self._proxies.values())

    def proxy(self, physics: Physics) -> Proxy:
        """The proxy of the task under ``physics`` (one of the grid's points; cached)."""
        if physics not in self._proxies:
            self._proxies[physics] = make_proxy(with_latent_physics(self.nominal.description, *physics),
                                                self.nominal.skills)
        return self._proxies[physics]

    def energies(self, tools: np.ndarray, controls: np.ndarray, outcomes: np.ndarray,
                 goal: np.ndarray | None = None) -> dict[Physics, float]:
        """The negative log posterior (up to a constant) of each grid point given n trials: ``tools``
        (n, n_tools), commanded ``controls`` (n, n_controls), real ``outcomes`` (n, 2).

        A trial that lands farther than ``offsets.mode_switch`` from every grid point's prediction is
        another outcome (the puck fell off the table), which no physics of the grid explains: it is
        left out at every point alike, as ModelAdapt's correction leaves it out."""
        outcomes = np.asarray(outcomes, dtype=float).reshape(-1, 2)
        residuals = {physics: self._residual(self.proxy(physics), tools, controls, outcomes, goal)
                     for physics in self.latent.points}
        explained = self.explained(residuals.values())
        return {physics: self._data_energy(residual[explained]) + self.latent.penalty(physics)
                for physics, residual in residuals.items()}

    def explained(self, residuals) -> np.ndarray:
        """(n,) whether some of these residual sets (each (n, 2)) brings a trial within ``mode_switch``."""
        return np.any([np.linalg.norm(r, axis=1) <= self.offsets.mode_switch for r in residuals], axis=0)

    @staticmethod
    def _residual(proxy: Proxy, tools, controls, outcomes: np.ndarray, goal) -> np.ndarray:
        return outcomes - proxy.outcomes(tools, controls, goal) if len(outcomes) else np.zeros((0, 2))

    def _data_energy(self, residual: np.ndarray) -> float:
        """``r^T C^-1 r / 2`` summed over x and y, with ``C = shift^2 11^T + scatter I`` (Sherman-Morrison)."""
        n = len(residual)
        scatter = self.offsets.local ** 2 + self.offsets.noise ** 2
        shared = self.offsets.shift ** 2 / (scatter + n * self.offsets.shift ** 2)
        return 0.5 * float(np.sum(residual ** 2) - shared * np.sum(residual.sum(axis=0) ** 2)) / scatter

    def infer(self, tools: np.ndarray, controls: np.ndarray, outcomes: np.ndarray,
              goal: np.ndarray | None = None) -> Physics:
        """The grid's MAP physics given the trials (see :meth:`energies`); ties go to the first point."""
        start = time.perf_counter()
        energies = self.energies(tools, controls, outcomes, goal)
        best = min(energies, key=energies.__getitem__)
        self.seconds.append(time.perf_counter() - start)
        return best


class PerMaterialInference(LatentPhysicsInference):
    """The MAP of one latent ``(s, d)`` per material the context's trials touched.

    The realistic setting draws each material (the object, each fixture, each tool of the catalog,
    each material-choice option) independently within the declared ranges, and a contact pair takes
    the mean of its two materials: the object's draw moves every pair alike, a tool's only the
    pairs with that tool. So each material gets its own latent with the prior of the declared ranges
    (:class:`LatentPhysicsPrior`, the same grid), the energy is the shared inference's data term
    plus the sum of the materials' prior penalties, and the materials no trial touched stay nominal
    (no evidence moves them: an untried tool is planned with its catalog values).

    The joint grid is too large (45 points per material), so the MAP is found by coordinate descent:
    from the shared inference's MAP on every touched material, each material in turn takes its best
    grid point with the others held (``sweeps`` rounds, stopping when none moves). An axis that does
    not move any trial's prediction (the friction of a frictionless pair, a restitution the proxy
    never reads) is held at nominal, so it costs no proxy call and its prior keeps it there.

    :param sweeps: rounds of coordinate descent.
    """

    #: A latent axis is read by the proxy where moving it across the grid moves a prediction this far (m).
    RELEVANT_MOVE = 1e-4

    def __init__(self, proxy: Proxy, latent: LatentPhysicsPrior = LatentPhysicsPrior(),
                 offsets: OffsetPrior = OffsetPrior(), sweeps: int = 2):
        super().__init__(proxy, latent, offsets)
        if isinstance(sweeps, bool) or not isinstance(sweeps, int) or sweeps < 1:
            raise ValueError(f"sweeps must be an integer >= 1, got {sweeps!r}")
        self.sweeps = sweeps
        self._material_proxies: dict[MaterialPhysics, Proxy] = {}
        self._material_calls = 0  # calls of the per-material proxies already dropped from the cache

    @property
    def calls(self) -> int:
        return super().calls + self._material_calls + sum(p.calls for p in self._material_proxies.values())

    def material_proxy(self, physics: MaterialPhysics) -> Proxy:
        """The proxy of the task under per-material ``physics`` (cached until the next :meth:`infer`)."""
        if physics not in self._material_proxies:
            self._material_proxies[physics] = make_proxy(
                with_material_physics(self.nominal.description, dict(physics)), self.nominal.skills)
        return self._material_proxies[physics]

    def infer(self, tools: np.ndarray, controls: np.ndarray, outcomes: np.ndarray,
              goal: np.ndarray | None = None) -> MaterialPhysics:
        """The per-material MAP physics given the trials: the (key, (s, d)) of the materials off nominal."""
        start = time.perf_counter()
        outcomes = np.asarray(outcomes, dtype=float).reshape(-1, 2)
        self._material_calls += sum(p.calls for p in self._material_proxies.values())
        self._material_proxies = {}
        if len(outcomes) == 0:
            self.seconds.append(time.perf_counter() - start)
            return ()
        residuals = {physics: self._residual(self.proxy(physics), tools, controls, outcomes, goal)
                     for physics in self.latent.points}
        explained = self.explained(residuals.values())
        shared = min(residuals, key=lambda p: self._data_energy(residuals[p][explained]) + self.latent.penalty(p))
        current = dict.fromkeys(trial_materials(self.nominal.description, tools), shared)

        def energy(physics: dict[MaterialKey, Physics]) -> float:
            proxy = self.material_proxy(_frozen(physics))
            data = self._data_energy(self._residual(proxy, tools, controls, outcomes, goal)[explained])
            return data + sum(self.latent.penalty(value) for value in physics.values())

        axes = self._relevant_axes(current, tools, controls, goal)
        current = {key: (value[0] if axes[key][0] else NOMINAL[0], value[1] if axes[key][1] else NOMINAL[1])
                   for key, value in current.items()}
        best = energy(current)
        for _ in range(self.sweeps):
            moved = False
            for key, (use_s, use_d) in axes.items():
                if not (use_s or use_d):
                    continue
                s_values = self.latent.friction_scales if use_s else (current[key][0],)
                d_values = self.latent.restitution_shifts if use_d else (current[key][1],)
                for point in ((s_value, d_value) for s_value in s_values for d_value in d_values):
                    if point == current[key]:
                        continue
                    trial = {**current, key: point}
                    value = energy(trial)
                    if value < best:
                        best, current, moved = value, trial, True
            if not moved:
                break
        self.seconds.append(time.perf_counter() - start)
        return _frozen(current)

    def _relevant_axes(self, physics: dict[MaterialKey, Physics], tools, controls, goal
                       ) -> dict[MaterialKey, tuple[bool, bool]]:
        """Per material, whether moving its s, its d to either end of the grid moves a prediction."""
        reference = self.material_proxy(_frozen(physics)).outcomes(tools, controls, goal)

        def moves(key: MaterialKey, axis: int, values: tuple[float, ...]) -> bool:
            for value in (values[0], values[-1]):
                point = list(physics[key])
                point[axis] = value
                predicted = self.material_proxy(_frozen({**physics, key: tuple(point)})).outcomes(tools, controls, goal)
                if np.max(np.abs(predicted - reference)) > self.RELEVANT_MOVE:
                    return True
            return False

        return {key: (moves(key, 0, self.latent.friction_scales), moves(key, 1, self.latent.restitution_shifts))
                for key in physics}


def _frozen(physics: dict[MaterialKey, Physics]) -> MaterialPhysics:
    """Per-material physics as its hashable form: the materials off nominal, sorted by key."""
    return tuple(sorted((key, tuple(value)) for key, value in physics.items() if tuple(value) != NOMINAL))


@dataclasses.dataclass(frozen=True)
class LatentAdaptConfig(ModelAdaptConfig):
    """ModelAdapt's settings plus the grid of latent physics and its prior.

    :param latent: the grid of latent physics and its prior (:class:`LatentPhysicsPrior`).
    :param per_material: one latent per material the trials touched (:class:`PerMaterialInference`)
        instead of one friction scale and one restitution shift for every material.
    """

    latent: LatentPhysicsPrior = LatentPhysicsPrior()
    per_material: bool = False

    def __post_init__(self):
        if not isinstance(self.per_material, bool):
            raise ValueError(f"LatentAdaptConfig.per_material must be True or False, got {self.per_material!r}")


class PhyPlanLatentAdaptAgent(PhyPlanModelAdaptAgent):
    """PhyPlan-LatentAdapt: ModelAdapt planning on the proxy of the context's MAP latent physics
    (:class:`LatentPhysicsInference`), re-inferred after each trial, with ModelAdapt's outcome
    correction fitted to the residuals against that proxy.

    :param config: the settings, default :attr:`preset`; ``adapt`` must be False. Its ``offsets`` are
        the correction's prior and the inference's likelihood of the residuals.
    """

    preset = LatentAdaptConfig()

    def __init__(self, config: LatentAdaptConfig | None = None):
        super().__init__(config)  # ModelAdapt's checks, against this class's preset type
        #: The inference of each task seen, by env id (its grid's proxies serve every context of the task).
        self.inferences: dict[str, LatentPhysicsInference] = {}

    @property
    def proxy_calls(self) -> int:
        return super().proxy_calls + sum(inference.calls for inference in self.inferences.values())

    def reset(self, task: TaskDescription, obs: Observation, seed: int) -> None:
        super().reset(task, obs, seed)
        if task.env_id not in self.inferences:
            inference = PerMaterialInference if self.config.per_material else LatentPhysicsInference
            self.inferences[task.env_id] = inference(self.raw_proxy, self.config.latent, self.config.offsets)
        self.inference = self.inferences[task.env_id]
        self.physics: Physics | MaterialPhysics = () if self.config.per_material else NOMINAL
        self._trials: list[tuple[Action, np.ndarray]] = []

    def learn_from_trial(self, action: Action, outcome_xy: np.ndarray) -> None:
        # The base proxy changes with the physics, so every trial's offset is recomputed against it.
        self._trials.append((action, outcome_xy))
        tools = np.array([np.asarray(a["tools"]) for a, _ in self._trials])
        controls = np.array([np.asarray(a["controls"], dtype=float) for a, _ in self._trials])
        self.physics = self.inference.infer(tools, controls, np.array([o for _, o in self._trials]), self.planner.goal)
        self.raw_proxy = (self.inference.material_proxy(self.physics) if self.config.per_material
                          else self.inference.proxy(self.physics))
        self.planner.proxy = OutcomeCorrectedProxy(self.raw_proxy, self.outcome_correction)
        self.outcome_correction.reset()
        for trial_action, trial_outcome in self._trials:
            super().learn_from_trial(trial_action, trial_outcome)

    def diagnostics(self) -> dict[str, Diagnostic]:
        """ModelAdapt's, the physics the context's last plan was made on (per material: the materials off
        nominal, ``key=s/d`` separated by spaces), and the mean seconds of one inference (so far, on this task)."""
        seconds = self.inference.seconds
        if self.config.per_material:
            physics = {"materials": " ".join(f"{key}={s:g}/{d:+g}" for key, (s, d) in self.physics)}
        else:
            physics = {"friction_scale": self.physics[0], "restitution_shift": self.physics[1]}
        return {**super().diagnostics(), **physics, "inference_s": float(np.mean(seconds)) if seconds else None}


@dataclasses.dataclass(frozen=True)
class RobustLatentAdaptConfig(RobustPlanning, LatentAdaptConfig):
    """LatentAdapt's settings with its plans scored under the declared execution error."""


class PhyPlanLatentAdaptRobustAgent(PhyPlanLatentAdaptAgent):
    """PhyPlan-LatentAdapt whose plans score the expected proxy reward (of the inferred physics, with
    the outcome correction) under the declared execution error."""

    preset = RobustLatentAdaptConfig()


class PhyPlanMaterialAdaptRobustAgent(PhyPlanLatentAdaptRobustAgent):
    """PhyPlan-LatentAdapt with robust plans and one latent per material (:class:`PerMaterialInference`)."""

    preset = RobustLatentAdaptConfig(per_material=True)
