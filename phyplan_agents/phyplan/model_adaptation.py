"""PhyPlan-ModelAdapt: PhyPlan that corrects its proxy's *outcomes* from the real trials, not its rewards.

The paper's residual GP (:mod:`~phyplan_agents.common.gp_ucb`) learns ``R_real - R_proxy``
over a construction's controls: that a tried action scored worse than predicted, not *why*. A
reward is a distance to the goal, so the residual says nothing of the direction of the miss, and
a correction fitted at one action does not tell the search where to aim instead.

Here the correction lives where the physics errs, in outcome space. Per (context, construction),
:class:`OutcomeCorrection` models the landing offset ``p_real - p_proxy`` (x and y, metres) over
the construction's used controls on the unit cube, updated after each real trial: a constant shift
plus a smooth Matern-5/2 part plus per-trial scatter, with a fixed prior (:class:`OffsetPrior`),
its posterior mean in closed form. :class:`OutcomeCorrectedProxy` wraps the task's proxy: its
outcome of an action is the proxy's plus the predicted offset, and its reward is the task's reward
of that outcome (:func:`phyplan_envs.description.reward`, as for every proxy). The planner searches
that proxy as it would the raw one, so an execution bias (a release that lands short) or a
material mismatch (a higher friction) that shifts the landings is corrected at every action near
the tried ones, and the search aims off by the offset. Far from every trial the prediction is the
(shrunk) mean shift of the construction's trials: a systematic shift is carried over to the whole
range. A construction not tried yet is predicted the shift of all the context's trials (its
landings share the context's calibration offsets and most of its materials), so that after a miss
the untried candidates are not preferred merely because nothing has been learnt about them.

:class:`PhyPlanModelAdaptAgent` is PhyPlan with its reward GP off (``adapt=False``: the outcome
correction replaces it, the two would count one error twice) and this correction on; everything
else (GFlowNet candidates, the control searches, the local replan after each trial, the shared
budget) is PhyPlan's, except that after a trial the candidates not tried yet are replanned too
(their predicted offset changed). See ``docs/phyplan.md``.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import torch

from phyplan_agents.common.checks import check_numbers
from phyplan_agents.eval.protocol import Action, Observation
from phyplan_agents.phyplan.agent import PhyPlanAgent, PhyPlanConfig
from phyplan_agents.phyplan.planning.planner import Construction
from phyplan_agents.phyplan.proxy import Proxy
from phyplan_envs.description import ControlLayout, TaskDescription

_XY = 2


@dataclasses.dataclass(frozen=True)
class OffsetPrior:
    """The prior of a construction's landing offsets ``b + f(u) + e`` (metres; ``u`` its unit controls).

    ``b`` is a constant shift (the context's calibration offsets and materials move every landing of
    the construction alike), ``f`` a smooth Matern-5/2 function of the controls (what the proxy gets
    wrong differently at different actions), ``e`` the fresh scatter of each trial.

    Fixed, not fitted: five trials cannot pin a GP's hyperparameters down, and a marginal likelihood
    without a noise floor explains every trial's scatter as signal (a few centimetres of scatter
    between two nearby trials become a steep slope, which the search then follows).

    :param shift: standard deviation of ``b``.
    :param local: standard deviation of ``f``.
    :param lengthscale: ``f``'s lengthscale, as a fraction of each control's range.
    :param noise: standard deviation of ``e`` (matched to the realistic setting's per-trial scatter,
        docs/realistic.md).
    :param mode_switch: an offset longer than this (metres) is a different outcome, not a bias: the
        ball left the bridge, fell off the table or missed the wedge where the proxy had it land. Such
        a trial says nothing about the shift and is not learnt from (the offsets this threshold
        separates: ``docs/phyplan.md``, "Mode switches are not biases").
    """

    shift: float = 0.04
    local: float = 0.02
    lengthscale: float = 0.2
    noise: float = 0.015
    mode_switch: float = 0.25

    def __post_init__(self):
        fields = ("shift", "local", "lengthscale", "noise", "mode_switch")
        check_numbers(self, positive=fields, finite=fields)

    def covariance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Prior covariance (n, m) of ``b + f`` between unit controls ``a`` (n, d) and ``b`` (m, d)."""
        r = np.sqrt(5.0) * np.linalg.norm(a[:, None, :] - b[None, :, :], axis=-1) / self.lengthscale
        return self.shift ** 2 + self.local ** 2 * (1.0 + r + r ** 2 / 3.0) * np.exp(-r)


class OutcomeCorrection:
    """The outcome corrections of one context: per construction tried, the posterior mean of its
    landing offsets ``p_real - p_proxy`` under :class:`OffsetPrior`, over its used controls in [0, 1].

    Near a trial the prediction is close to that trial's offset (less its share of scatter); far from
    every trial it is the posterior mean of the shift ``b``. A construction not tried yet is
    predicted the shift that all the context's trials suggest (the same shrinkage, their mean).

    :param layout: the task's control layout (which controls a construction uses, their bounds).
    :param prior: the offsets' prior.
    """

    def __init__(self, layout: ControlLayout, prior: OffsetPrior = OffsetPrior()):
        self.layout = layout
        self.prior = prior
        self._trials: dict[Construction, tuple[list[np.ndarray], list[np.ndarray]]] = {}
        self._weights: dict[Construction, np.ndarray] = {}  # (K + noise I)^-1 Y of each construction
        self.mode_switches = 0  # trials of this context not learnt from (their offset beyond prior.mode_switch)

    def reset(self) -> None:
        """Forget the previous context's trials."""
        self._trials.clear()
        self._weights.clear()
        self.mode_switches = 0

    @property
    def constructions(self) -> tuple[Construction, ...]:
        """The constructions with at least one trial in this context."""
        return tuple(self._trials)

    def trials(self, construction: Construction) -> int:
        """How many real trials of ``construction`` the correction has seen in this context."""
        return len(self._trials.get(construction, ([], []))[1])

    def add(self, construction: Construction, unit_controls: np.ndarray, offset: np.ndarray) -> bool:
        """Record a trial of ``construction`` at ``unit_controls`` (its used controls in [0, 1]) that
        landed ``offset`` (x, y) from the proxy's outcome, and update its posterior on all of its trials.

        Returns False, recording nothing, for an offset beyond ``prior.mode_switch`` (another outcome
        than the proxy's, not a bias; counted in :attr:`mode_switches`)."""
        offset = np.asarray(offset, dtype=float).reshape(-1)
        if offset.shape != (_XY,) or not np.all(np.isfinite(offset)):
            raise ValueError(f"an outcome offset is a finite (dx, dy), got {offset!r}")
        if np.linalg.norm(offset) > self.prior.mode_switch:
            self.mode_switches += 1
            return False
        points, offsets = self._trials.setdefault(tuple(construction), ([], []))
        points.append(np.asarray(unit_controls, dtype=float).reshape(-1))
        offsets.append(offset)
        x = np.stack(points)
        covariance = self.prior.covariance(x, x) + self.prior.noise ** 2 * np.eye(len(x))
        self._weights[tuple(construction)] = np.linalg.solve(covariance, np.stack(offsets))
        return True

    @property
    def context_offset(self) -> np.ndarray:
        """The shift predicted for a construction not tried yet (zeros before the first trial): the
        posterior mean of ``b`` from the mean of all the context's offsets, whose landings share the
        context's calibration and materials (each trial's ``f`` counted as scatter)."""
        offsets = [o for _, construction_offsets in self._trials.values() for o in construction_offsets]
        if not offsets:
            return np.zeros(_XY)
        prior, n = self.prior, len(offsets)
        shrinkage = n * prior.shift ** 2 / (n * prior.shift ** 2 + prior.local ** 2 + prior.noise ** 2)
        return shrinkage * np.mean(offsets, axis=0)

    def offsets(self, construction: Construction, unit_controls: np.ndarray) -> np.ndarray:
        """Predicted offsets (m, 2) of ``construction`` at ``unit_controls`` (m, d)."""
        unit_controls = np.asarray(unit_controls, dtype=float)
        if construction not in self._trials:
            return np.broadcast_to(self.context_offset, (len(unit_controls), _XY)).copy()
        points = np.stack(self._trials[construction][0])
        unit_controls = unit_controls.reshape(len(unit_controls), -1)
        return self.prior.covariance(unit_controls, points) @ self._weights[construction]

    def predict(self, tools: np.ndarray, controls: np.ndarray) -> np.ndarray:
        """Predicted offsets (N, 2) of N actions: ``tools`` (N, n_tools), ``controls`` (N, n_controls), physical."""
        predicted = np.broadcast_to(self.context_offset, (len(tools), _XY)).copy()
        for construction in self._trials:
            rows = np.flatnonzero((tools == np.array(construction)).all(axis=1))
            if len(rows):
                used = list(self.layout.used_by(construction))
                predicted[rows] = self.offsets(construction, self.layout.to_unit(controls[np.ix_(rows, used)], used))
        return predicted


class OutcomeCorrectedProxy(Proxy):
    """A task's proxy whose outcomes carry the context's :class:`OutcomeCorrection`.

    Its calls are the wrapped proxy's (one call of this one is one call of that one, which counts it).

    :param proxy: the task's proxy.
    :param correction: the context's outcome correction (read at every call: a new trial shows at once).
    """

    def __init__(self, proxy: Proxy, correction: OutcomeCorrection):
        super().__init__(proxy.description, proxy.skills)
        self.proxy = proxy
        self.correction = correction

    def _simulate(self, tools: torch.Tensor, controls: torch.Tensor, goal: torch.Tensor | None) -> torch.Tensor:
        outcomes = self.proxy.outcomes(tools, controls, None if goal is None else goal.numpy())
        offsets = self.correction.predict(tools.numpy(), controls.numpy())
        return torch.as_tensor(outcomes + offsets, dtype=controls.dtype)


@dataclasses.dataclass(frozen=True)
class ModelAdaptConfig(PhyPlanConfig):
    """PhyPlan's settings with the reward GP off, plus the prior of the landing offsets.

    :param offsets: the prior of each construction's landing offsets (:class:`OffsetPrior`).
    """

    adapt: bool = False
    offsets: OffsetPrior = OffsetPrior()


class PhyPlanModelAdaptAgent(PhyPlanAgent):
    """PhyPlan-ModelAdapt: PhyPlan whose plans are searched on a proxy corrected by the landing offsets
    of the context's real trials (:class:`OutcomeCorrection`), instead of its GP reward correction.

    After each trial (but the last) the constructions whose predictions changed are replanned: the
    one played and the candidates not tried yet. Each gets two searches, PhyPlan's local replan
    (``replan_search`` within ``replan_radius`` of its plan) and a search of the whole range
    (``control_search``), and keeps the better: an offset of several centimetres may need an aim
    the local box does not contain.

    :param config: the settings, default :attr:`preset`; ``adapt`` must be False (the reward GP stays off).
    """

    preset = ModelAdaptConfig()

    def __init__(self, config: ModelAdaptConfig | None = None):
        config = self.preset if config is None else config
        expected = type(self.preset)  # a subclass's preset says which config it needs (its extra settings)
        if not isinstance(config, expected):
            raise TypeError(f"{type(self).__name__} takes a {expected.__name__} (it holds the settings of its "
                            f"correction), got {type(config).__name__}")
        if config.adapt:
            raise ValueError(f"{type(self).__name__} corrects outcomes instead of rewards: its config needs "
                             f"adapt=False, got adapt={config.adapt!r}")
        super().__init__(config)

    def reset(self, task: TaskDescription, obs: Observation, seed: int) -> None:
        # Before the first trial the corrected proxy answers as the raw one: PhyPlan's reset plans on it.
        super().reset(task, obs, seed)
        self.outcome_correction = OutcomeCorrection(task.layout, self.config.offsets)
        self.raw_proxy = self.planner.proxy
        self.planner.proxy = OutcomeCorrectedProxy(self.raw_proxy, self.outcome_correction)

    def diagnostics(self) -> dict[str, float]:
        """The context's trials whose landing was too far from the proxy's to learn from (``mode_switch``)."""
        return {"mode_switches": float(self.outcome_correction.mode_switches)}

    def observe(self, action: Action, reward: float, outcome_xy: np.ndarray, obs: Observation) -> None:
        if float(np.asarray(obs["trials_left"]).reshape(-1)[0]) == 0:  # no plan is needed after the last trial
            return
        construction = tuple(int(o) for o in action["tools"])
        self.learn_from_trial(action, np.asarray(outcome_xy, dtype=float))
        replan = [c for c in self.candidates if c == construction or self.outcome_correction.trials(c) == 0]
        config = self.config
        local = self.planner.search(replan, config.replan_search, around=[self.plans[c].unit for c in replan],
                                    radius=config.replan_radius or 0.5)
        whole = self.planner.search(replan, config.control_search)
        self.plans.update((c, max(a, b, key=lambda result: result.value)) for c, a, b in zip(replan, local, whole))

    def learn_from_trial(self, action: Action, outcome_xy: np.ndarray) -> None:
        """Add the trial's landing offset from the outcome of ``self.raw_proxy`` (the base proxy the
        correction is fitted against) to the outcome correction. Subclasses that change the base
        proxy override this (PhyPlan-LatentAdapt: the proxy of the inferred physics)."""
        construction = tuple(int(o) for o in action["tools"])
        predicted = self.raw_proxy.outcomes(np.asarray(action["tools"])[None], np.asarray(action["controls"])[None],
                                            self.planner.goal)[0]
        self.outcome_correction.add(construction, self.planner.unit_of(construction, action), outcome_xy - predicted)
