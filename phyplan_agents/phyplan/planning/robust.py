"""Scoring controls by the reward they are expected to get when executed, not the reward they get as commanded.

The realistic robot executes every control with an error (``docs/realistic.md`` section 3) whose
spreads the description declares (``TaskDescription.tolerances.controls``: per entry of the
controls vector a per-context calibration sd and a per-trial repeatability sd). A plan on a knife
edge (Bridge: a puck path a few centimetres from a deck's rail) scores best as commanded and lands
off the deck once executed. :class:`ControlScorer` scores each candidate action by a risk measure of
its proxy rewards under K perturbations drawn from the declared error: ``mean - k sd`` over the K
(``k = 0``: the expected reward). The per-context calibration offset is unknown at plan time, so
both parts count as noise: a control's perturbation sd is ``sqrt(calibration^2 + repeatability^2)``.

* **Common random numbers.** The K perturbations are drawn once per context (standard normals, from
  a child of the agent's generator: ``rng.spawn``, which leaves the agent's own stream as it was, so
  the GFlowNet and the searches draw what they would without robustness) and reused for every candidate and every call: the score is a
  deterministic function of the action within the context, so the searches compare candidates on
  the same draws, a search's value of its plan is the score of that plan (what
  :meth:`~phyplan_agents.phyplan.planning.planner.ContextPlanner.record_trial` relies on), and a run
  reproduces from its seed.
* **One proxy call.** N candidates become N x K rows of one ``proxy.rewards`` call.
* **Exactness where nothing is declared.** Where the description declares no execution error (the
  ideal setting), scores are the proxy's rewards, no random number is drawn, and the planner
  behaves as without robustness, bit for bit.

What the perturbations follow is the environment's execution rule as ``docs/realistic.md`` states
it: full-turn yaws wrap into their range, every other control is clipped (by the proxy); a slot's
polar angle (an extra in rad) errs by a tangential position error, declared in m, turned into
radians at the slot's distance, which the slot's placement gives (``PolarPlace.radius``: Bridge's
gap a constant 0.375 m, Ricochet's the ``slot2_radius`` control of each candidate). A fixed-place
tool's misplacement stays exact here (no control carries it): millimetres against the centimetres
the yaws and swing planes move a landing.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from phyplan_agents.common.checks import check_numbers
from phyplan_agents.phyplan.proxy import Proxy
from phyplan_envs.description import PolarPlace, TaskDescription


@dataclasses.dataclass(frozen=True)
class RobustScoring:
    """How :class:`ControlScorer` turns the K perturbed proxy rewards of an action into its score.

    :param perturbations: K, the perturbed executions of each candidate (at least 2: a spread needs two).
    :param sd_weight: k of the score ``mean - k sd`` over the K rewards (0: the expected reward).
    :param construction_search: score the GFlowNet's construction search robustly too (K times its
        proxy evaluations); the searches of the plans to play always are.
    """

    perturbations: int = 8
    sd_weight: float = 0.0
    construction_search: bool = False

    def __post_init__(self):
        check_numbers(self, positive=("perturbations",), non_negative=("sd_weight",), finite=("sd_weight",))
        if self.perturbations < 2:
            raise ValueError(f"RobustScoring.perturbations must be at least 2 (a spread needs two executions), "
                             f"got {self.perturbations!r}")


class ExecutionScatter:
    """The declared execution error of a task's controls, as the scorer perturbs them.

    :param description: the task's public description; its ``tolerances.controls`` give the spreads
        (none declared: every control exact).
    """

    def __init__(self, description: TaskDescription):
        layout = description.layout
        declared = description.tolerances.controls
        if declared and len(declared) != len(layout.controls):
            raise ValueError(f"{description.name}: the tolerances declare {len(declared)} controls, "
                             f"the layout has {len(layout.controls)}")
        sd = np.array([math.hypot(t.calibration_sd, t.repeatability_sd) for t in declared]) if declared \
            else np.zeros(len(layout.controls))
        self._wraps = np.isclose(layout.high - layout.low, 2 * math.pi)
        self._low, self._span = layout.low, layout.high - layout.low
        # A slot angle's figure is a tangential position (m): radians at the slot's distance, which its
        # placement gives as a constant (fixed here) or as the control that sets it (per candidate).
        self._angle_radius: dict[int, int] = {}
        for slot in description.slots:
            place = slot.placement
            if isinstance(place, PolarPlace) and isinstance(place.angle, str):
                angle = layout.index(place.angle)
                if isinstance(place.radius, str):
                    self._angle_radius[angle] = layout.index(place.radius)
                else:
                    sd[angle] /= max(float(place.radius), 1e-6)
        self.sd = sd

    @property
    def exact(self) -> bool:
        """True when no control errs (nothing to perturb)."""
        return not bool(np.any(self.sd > 0))

    def perturbed(self, controls: np.ndarray, noise: np.ndarray) -> np.ndarray:
        """``controls`` (N, n) executed with each of the standard-normal ``noise`` rows (K, n): (N, K, n).

        Full-turn yaws wrap into their range; the proxy clips the rest, as the env does."""
        sd = np.broadcast_to(self.sd, controls.shape).copy()
        for angle, radius in self._angle_radius.items():
            sd[:, angle] = self.sd[angle] / np.maximum(controls[:, radius], 1e-6)
        executed = controls[:, None, :] + sd[:, None, :] * noise[None, :, :]
        wrapped = self._low + np.mod(executed - self._low, self._span)
        return np.where(self._wraps, wrapped, executed)


class ControlScorer:
    """Scores candidate actions of one context on a proxy: as commanded, or robustly (:class:`RobustScoring`).

    :param description: the task's public description (its declared execution error).
    :param scoring: the robust score's settings; None: every score is the proxy's reward as commanded.
    :param rng: the agent's generator; the context's K perturbations are drawn here, once, from a
        child of it (its own stream is left as it was; nothing is spawned when no execution error is
        declared or ``scoring`` is None).
    """

    def __init__(self, description: TaskDescription, scoring: RobustScoring | None, rng: np.random.Generator):
        self.scoring = scoring
        self.scatter = ExecutionScatter(description)
        self.noise = None
        if scoring is not None and not self.scatter.exact:
            self.noise = rng.spawn(1)[0].standard_normal((scoring.perturbations, len(self.scatter.sd)))

    @property
    def robust(self) -> bool:
        """Whether the scorer perturbs (robust settings and a declared execution error; False: every
        score and spread is the proxy's as commanded)."""
        return self.noise is not None

    def scores(self, proxy: Proxy, tools: np.ndarray, controls: np.ndarray, goal: np.ndarray,
               robust: bool = True) -> np.ndarray:
        """The score (N,) of each candidate: ``tools`` (N, n_tools), physical ``controls`` (N, n).

        :param robust: score under the execution error (if the scorer is robust); False: as commanded.
        """
        if not (robust and self.robust):
            return proxy.rewards(tools, controls, goal)
        mean, sd = self.spread(proxy, tools, controls, goal)
        return mean - self.scoring.sd_weight * sd

    def spread(self, proxy: Proxy, tools: np.ndarray, controls: np.ndarray, goal: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
        """Mean and standard deviation (N,) each of the candidates' proxy rewards over the K perturbed
        executions, in one proxy call; the reward as commanded and 0 where the scorer is not robust."""
        tools, controls = np.asarray(tools), np.asarray(controls, dtype=float)
        if not self.robust:
            return proxy.rewards(tools, controls, goal), np.zeros(len(tools))
        n, k = len(tools), len(self.noise)
        executed = self.scatter.perturbed(controls, self.noise).reshape(n * k, -1)
        rewards = proxy.rewards(np.repeat(tools, k, axis=0), executed, goal).reshape(n, k)
        return rewards.mean(axis=1), rewards.std(axis=1)
