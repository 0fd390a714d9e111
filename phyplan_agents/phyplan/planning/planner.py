"""Control planning for the constructions of one context: proxy simulator + GP-UCB correction + MCTS.

:class:`ContextPlanner` turns :func:`~phyplan_agents.phyplan.planning.mcts.search_controls`' unit-cube rows
into env actions, scores them in one proxy call per MCTS call (every construction of the call
at once) with its :class:`~phyplan_agents.phyplan.planning.robust.ControlScorer` (the proxy's reward
as commanded, or a risk measure of it under the declared execution error) and adds the GP-UCB
term of each construction's residual GP; it also records the real trials into that GP. Every score
of an action the planner uses goes through that one scorer.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from phyplan_agents.common.gp_ucb import RewardCorrection
from phyplan_agents.phyplan.planning.mcts import BatchObjective, MCTSConfig, SearchResult, search_controls
from phyplan_agents.phyplan.planning.robust import ControlScorer
from phyplan_agents.eval.protocol import Action, ConstructionControls
from phyplan_agents.phyplan.proxy import Proxy
from phyplan_envs.description import TaskDescription

Construction = tuple[int, ...]  # the ``tools`` entry of an action: tool option per slot, then material choices


class ContextPlanner:
    """Plans controls for constructions of one context (goal) on the proxy.

    :param task: the task's public description.
    :param proxy: its batched proxy simulator.
    :param goal: the context's goal xy.
    :param correction: the context's GP-UCB correction, or None to plan on the raw proxy (GP off).
    :param rng: the randomness of the searches (random completions, ties).
    :param scorer: how an action is scored on the proxy; default: its reward as commanded.
    :param robust_plans: the plans to play are searched on the scorer's robust scores (the default of
        :meth:`search`); False: on the rewards as commanded (the scorer may still give spreads).
    """

    def __init__(self, task: TaskDescription, proxy: Proxy, goal: np.ndarray, correction: RewardCorrection | None,
                 rng: np.random.Generator, scorer: ControlScorer | None = None, robust_plans: bool = False):
        self.task, self.proxy, self.goal, self.correction, self.rng = task, proxy, np.asarray(goal, float), correction, rng
        self.scorer = ControlScorer(task, None, rng) if scorer is None else scorer
        self.robust_plans = robust_plans
        self._spaces: dict[Construction, ConstructionControls] = {}

    def controls_of(self, construction: Construction) -> ConstructionControls:
        """The controls ``construction`` uses (cached)."""
        if construction not in self._spaces:
            self._spaces[construction] = ConstructionControls(self.task, construction)
        return self._spaces[construction]

    def search(self, constructions: Sequence[Construction], config: MCTSConfig, corrected: bool = True,
               around: Sequence[np.ndarray] | None = None, radius: float = 0.5, robust: bool | None = None
               ) -> list[SearchResult]:
        """One MCTS per construction, all against the same batched proxy calls.

        :param corrected: add the GP-UCB term to every score (if the planner has a correction).
        :param around: search each construction's controls within +- ``radius`` of these (in [0, 1]).
        :param robust: score under the execution error (if the scorer is robust); False: as commanded;
            None: as the plans to play (``robust_plans``).
        """
        robust = self.robust_plans if robust is None else robust
        dims = [self.controls_of(c).dim for c in constructions]
        return search_controls(dims, self._objective(list(constructions), corrected, robust), config, self.rng,
                               around, radius)

    def action(self, construction: Construction, unit: np.ndarray) -> Action:
        """The env action of ``construction`` with its used controls at ``unit`` (in [0, 1])."""
        space = self.controls_of(construction)
        return space.action(self.task.layout.from_unit(unit, space.indices))

    def unit_of(self, construction: Construction, action: Action) -> np.ndarray:
        """The used controls of ``action`` mapped to [0, 1]."""
        indices = self.controls_of(construction).indices
        return self.task.layout.to_unit(np.asarray(action["controls"], dtype=float)[list(indices)], indices)

    def record_trial(self, construction: Construction, action: Action, reward: float, plan: SearchResult) -> None:
        """Add a real trial of ``construction`` (its executed ``action`` and ``reward``) to its residual GP.

        ``plan`` is the search whose action was played (scored as ``robust_plans`` says). For a
        deterministic score its ``value`` is the corrected score of that action, so the score is
        ``value - correction`` and costs no proxy call; an executed action that differs from the
        plan's (clipped) is scored anew. A correction that weighs each trial by the reward scatter
        the proxy predicts under the execution error (``needs_scatter``) gets it (one proxy call).
        """
        if self.correction is None:
            return
        unit = self.unit_of(construction, action)
        tools, controls = np.array([construction]), np.asarray(action["controls"], dtype=float)[None]
        if np.allclose(unit, plan.unit) and np.isfinite(plan.value):
            proxy_reward = plan.value - self.correction.ucb_terms(construction, unit[None])[0]
        else:
            proxy_reward = self.scorer.scores(self.proxy, tools, controls, self.goal, self.robust_plans)[0]
        scatter = self.scorer.spread(self.proxy, tools, controls, self.goal)[1][0] if self.correction.needs_scatter \
            else 0.0
        self.correction.add(construction, unit, reward, proxy_reward, scatter)

    def _objective(self, constructions: list[Construction], corrected: bool, robust: bool) -> BatchObjective:
        tools_of = np.array(constructions, dtype=np.int64).reshape(len(constructions), -1)
        spaces = [self.controls_of(c) for c in constructions]
        correction = self.correction if corrected else None

        layout = self.task.layout

        def evaluate(owner: np.ndarray, unit: np.ndarray) -> np.ndarray:
            controls = np.tile(layout.midpoint, (len(owner), 1))  # unused controls: mid-range
            terms = np.zeros(len(owner))
            for search in np.unique(owner):
                rows = np.flatnonzero(owner == search)
                space = spaces[search]
                values = unit[rows, :space.dim]
                controls[np.ix_(rows, space.indices)] = layout.from_unit(values, space.indices)
                if correction is not None:
                    terms[rows] = correction.ucb_terms(constructions[search], values)
            return self.scorer.scores(self.proxy, tools_of[owner], controls, self.goal, robust) + terms

        return evaluate
