"""PhyPlan-ModelAdapt: PhyPlan that corrects its proxy's *outcomes* from the real trials, not its rewards.

The paper's residual GP (:mod:`~phyplan_agents.phyplan.planning.gp`) learns ``R_real - R_proxy``
over a construction's controls: that a tried action scored worse than predicted, not *why*. A
reward is a distance to the goal, so the residual says nothing of the direction of the miss, and
a correction fitted at one action does not tell the search where to aim instead.

Here the correction lives where the physics errs, in outcome space. Per (context, construction),
:class:`OutcomeCorrection` fits a GP of the landing offset ``p_real - p_proxy`` (x and y, metres)
over the construction's used controls on the unit cube, refitted after each real trial.
:class:`OutcomeCorrectedProxy` wraps the task's proxy: its outcome of an action is the proxy's
plus the predicted offset, and its reward is the task's reward of that outcome
(:func:`phyplan_envs.description.reward`, as for every proxy). The planner searches that proxy as
it would the raw one, so an execution bias (a release that lands short) or a material mismatch (a
higher friction) that shifts the landings is corrected at every action near the tried ones, and
the search aims off by the offset. Far from every trial the GP returns to its mean, the mean
offset of the construction's trials: a systematic shift is carried over to the whole range. A
construction not tried yet is predicted the mean offset of all the context's trials (its landings
share the context's calibration offsets and most of its materials), so that after a miss the
untried candidates are not preferred merely because nothing has been learnt about them.

:class:`PhyPlanModelAdaptAgent` is PhyPlan with its reward GP off (``adapt=False``: the outcome
correction replaces it, the two would count one error twice) and this correction on; everything
else (GFlowNet candidates, the control searches, the local replan after each trial, the shared
budget) is PhyPlan's, except that after a trial the candidates not tried yet are replanned too
(their predicted offset changed). See ``docs/phyplan.md``.
"""
from __future__ import annotations

import numpy as np
import torch

from phyplan_agents.eval.protocol import Action, Observation
from phyplan_agents.phyplan.agent import PhyPlanAgent, PhyPlanConfig
from phyplan_agents.phyplan.planning.gp import ResidualGP
from phyplan_agents.phyplan.planning.planner import Construction
from phyplan_agents.phyplan.proxy import Proxy
from phyplan_envs.description import ControlLayout, TaskDescription

_XY = 2


class OutcomeCorrection:
    """The outcome corrections of one context: per construction tried, a GP of its landing offsets.

    Each coordinate of the offset ``p_real - p_proxy`` is a :class:`~phyplan_agents.phyplan.planning.gp.ResidualGP`
    over the construction's used controls in [0, 1] (its targets scaled by their root mean square,
    at least 1 cm: a smaller offset is within the per-trial scatter of the realistic setting).

    :param layout: the task's control layout (which controls a construction uses, their bounds).
    :param iterations: Adam steps of each refit.
    """

    def __init__(self, layout: ControlLayout, iterations: int = 40):
        self.layout = layout
        self.iterations = iterations
        self._trials: dict[Construction, tuple[list[np.ndarray], list[np.ndarray]]] = {}
        self._gps: dict[Construction, tuple[ResidualGP, ...]] = {}

    def reset(self) -> None:
        """Forget the previous context's trials."""
        self._trials.clear()
        self._gps.clear()

    @property
    def constructions(self) -> tuple[Construction, ...]:
        """The constructions with at least one trial in this context."""
        return tuple(self._trials)

    def trials(self, construction: Construction) -> int:
        """How many real trials of ``construction`` the correction has seen in this context."""
        return len(self._trials.get(construction, ([], []))[1])

    def add(self, construction: Construction, unit_controls: np.ndarray, offset: np.ndarray) -> None:
        """Record a trial of ``construction`` at ``unit_controls`` (its used controls in [0, 1]) that
        landed ``offset`` (x, y) from the proxy's outcome, and refit its GPs on all of its trials."""
        offset = np.asarray(offset, dtype=float).reshape(-1)
        if offset.shape != (_XY,) or not np.all(np.isfinite(offset)):
            raise ValueError(f"an outcome offset is a finite (dx, dy), got {offset!r}")
        points, offsets = self._trials.setdefault(tuple(construction), ([], []))
        points.append(np.asarray(unit_controls, dtype=float).reshape(-1))
        offsets.append(offset)
        if points[0].size:  # a construction without controls has one outcome: its mean offset is all there is
            x, y = np.stack(points), np.stack(offsets)
            self._gps[tuple(construction)] = tuple(ResidualGP(x, y[:, axis], self.iterations) for axis in range(_XY))

    @property
    def context_offset(self) -> np.ndarray:
        """The mean offset of every trial of the context (zeros before the first): the prediction for
        a construction not tried yet, whose landings share the context's calibration and materials."""
        offsets = [o for _, construction_offsets in self._trials.values() for o in construction_offsets]
        return np.mean(offsets, axis=0) if offsets else np.zeros(_XY)

    def offsets(self, construction: Construction, unit_controls: np.ndarray) -> np.ndarray:
        """Predicted offsets (m, 2) of ``construction`` at ``unit_controls`` (m, d)."""
        unit_controls = np.asarray(unit_controls, dtype=float)
        if construction not in self._trials:
            return np.broadcast_to(self.context_offset, (len(unit_controls), _XY)).copy()
        gps = self._gps.get(construction)
        if gps is None:
            return np.broadcast_to(np.mean(self._trials[construction][1], axis=0), (len(unit_controls), _XY)).copy()
        return np.stack([gp.predict(unit_controls)[0] for gp in gps], axis=1)

    def predict(self, tools: np.ndarray, controls: np.ndarray) -> np.ndarray:
        """Predicted offsets (N, 2) of N actions: ``tools`` (N, n_tools), ``controls`` (N, n_controls) physical."""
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
    :param correction: the context's outcome correction (read at every call: refits show at once).
    """

    def __init__(self, proxy: Proxy, correction: OutcomeCorrection):
        super().__init__(proxy.description, proxy.skills)
        self.proxy = proxy
        self.correction = correction

    def _simulate(self, tools: torch.Tensor, controls: torch.Tensor, goal: torch.Tensor | None) -> torch.Tensor:
        outcomes = self.proxy.outcomes(tools, controls, None if goal is None else goal.numpy())
        return torch.as_tensor(outcomes + self.correction.predict(tools.numpy(), controls.numpy()), dtype=controls.dtype)


class PhyPlanModelAdaptAgent(PhyPlanAgent):
    """PhyPlan-ModelAdapt: PhyPlan whose plans are searched on a proxy corrected by the landing offsets
    of the context's real trials (:class:`OutcomeCorrection`), instead of its GP reward correction.

    :param config: PhyPlan's settings; ``adapt`` must be False (the reward GP stays off).
    :param outcome_iterations: Adam steps of each refit of an outcome GP.
    """

    def __init__(self, config: PhyPlanConfig = PhyPlanConfig(adapt=False), outcome_iterations: int = 40):
        if config.adapt:
            raise ValueError("PhyPlanModelAdaptAgent corrects outcomes instead of rewards: its config needs "
                             f"adapt=False, got adapt={config.adapt!r}")
        super().__init__(config)
        self.outcome_iterations = outcome_iterations

    def reset(self, task: TaskDescription, obs: Observation, seed: int) -> None:
        # Before the first trial the corrected proxy answers as the raw one: PhyPlan's reset plans on it.
        super().reset(task, obs, seed)
        self.outcome_correction = OutcomeCorrection(task.layout, self.outcome_iterations)
        self.raw_proxy = self.planner.proxy
        self.planner.proxy = OutcomeCorrectedProxy(self.raw_proxy, self.outcome_correction)

    def observe(self, action: Action, reward: float, outcome_xy: np.ndarray, obs: Observation) -> None:
        if float(np.asarray(obs["trials_left"]).reshape(-1)[0]) == 0:  # no plan is needed after the last trial
            return
        construction = tuple(int(o) for o in action["tools"])
        predicted = self.raw_proxy.outcomes(np.asarray(action["tools"])[None], np.asarray(action["controls"])[None],
                                            self.planner.goal)[0]
        self.outcome_correction.add(construction, self.planner.unit_of(construction, action),
                                    np.asarray(outcome_xy, dtype=float) - predicted)
        # Replan what the trial changed, around the previous plans: the construction played (its GP)
        # and every candidate not tried yet (the context's mean offset); the other plans stand.
        replan = [c for c in self.candidates if c == construction or self.outcome_correction.trials(c) == 0]
        config = self.config
        around = None if config.replan_radius is None else [self.plans[c].unit for c in replan]
        results = self.planner.search(replan, config.replan_search, around=around, radius=config.replan_radius or 0.5)
        self.plans.update(zip(replan, results))
