"""PhyPlan (paper sections 5-6): GFlowNet tool selection, soft-adaptive MCTS controls, GP reward correction.

Per context (goal), in ``reset``:

1. A GFlowNet over the task's constructions is trained on the proxy: the reward of a construction
   is the best proxy reward a (reduced) MCTS finds for its controls, GP off, no real trial; the
   MCTS results are cached per construction and computed for all new constructions of a sampling
   round at once. The reward depends on the goal, so this runs per context: it is reasoning time
   and counts towards the first trial's.
2. The ``top_k`` constructions by policy probability become the candidates; each gets a plan, a
   full MCTS of its controls (one batched search for all of them).

Then the budget of real trials (5: **all candidates share it**):

* ``act`` plays the candidate whose plan has the highest value: its corrected reward
  ``R_proxy + mu + beta^(1/2) sigma`` once the candidate has a trial, its proxy reward before (so
  the first trial goes to the best-looking candidate, and a candidate whose trial disappointed
  yields to one not tried yet when that one now looks better);
* ``observe`` adds the trial to that construction's residual GP (refitted) and re-plans that
  construction with the new correction, around its previous plan; the other candidates' plans
  stand (their GPs did not change).

``PhyPlanConfig(adapt=False)`` is PhyPlan-NoAdapt (GP off: the same searches on the raw proxy,
replanned with fresh randomness after each trial); :class:`PhyPlanConvMCTSAgent` backs up means in
all three searches. See ``docs/phyplan.md``.

Run it::

    phyplan-eval --agent phyplan --task all --contexts 20
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from phyplan_agents.phyplan.planning import ConstructionGFlowNet, GFlowNetConfig, MCTSConfig, \
    RewardCorrection, SearchResult, train_gflownet
from phyplan_agents.phyplan.planning.planner import Construction, ContextPlanner
from phyplan_agents.eval.protocol import Action, Agent, AgentCapabilities, Observation
from phyplan_agents.phyplan.proxy import Proxy, make_proxy
from phyplan_envs.description import TaskDescription


@dataclasses.dataclass(frozen=True)
class PhyPlanConfig:
    """PhyPlan's settings; the defaults are the paper's where it gives them.

    :param adapt: correct the proxy rewards by the GP of the real trials (False: PhyPlan-NoAdapt).
    :param control_search: the MCTS planning a candidate's controls before each trial: the paper's
        (D = 20, K = 25, c = 0.7, softmax backup) plus two additions of ours, ``keep_best`` and one
        refinement pass (see :class:`~phyplan_agents.phyplan.planning.mcts.MCTSConfig`).
    :param construction_search: the MCTS whose best proxy reward is the GFlowNet's reward of a
        construction (GP off); coarser than ``control_search`` because it runs for every
        construction the GFlowNet samples.
    :param replan_search: the MCTS planning a construction again after each of its trials.
    :param replan_radius: that search covers +- this fraction of each control's range around the
        construction's previous plan (where its GP has learnt most; half the proxy calls of a full
        search with refinement); None: the whole range.
    :param gflownet: the GFlowNet's training.
    :param top_k: candidate constructions taken from the GFlowNet (the paper: 3).
    :param beta_sqrt: GP-UCB's beta^(1/2) (the paper: 0.5).
    :param gp_iterations: Adam steps of each refit of a residual GP.
    """

    adapt: bool = True
    control_search: MCTSConfig = MCTSConfig(keep_best=True, refinements=1)
    construction_search: MCTSConfig = MCTSConfig(divisions=10, iterations=11, completions=1)
    replan_search: MCTSConfig = MCTSConfig(keep_best=True)
    replan_radius: float | None = 0.1
    gflownet: GFlowNetConfig = GFlowNetConfig()
    top_k: int = 3
    beta_sqrt: float = 0.5
    gp_iterations: int = 40


class PhyPlanAgent(Agent):
    """PhyPlan: chooses the construction (GFlowNet top-k) and its controls (MCTS + GP-UCB).

    :param config: see :class:`PhyPlanConfig`.

    ``gflownet_callback(step, model)``, if set, runs after every GFlowNet training step (the
    figures script records the construction distribution with it).
    """

    capabilities = AgentCapabilities(chooses_tools=True)

    def __init__(self, config: PhyPlanConfig = PhyPlanConfig()):
        self.config = config
        self.gflownet_callback: Callable[[int, ConstructionGFlowNet], None] | None = None
        self.correction = RewardCorrection(config.beta_sqrt, config.gp_iterations)
        self._proxies: dict[str, Proxy] = {}

    @property
    def proxy_calls(self) -> int:
        """Proxy-simulator calls made so far (the harness records how many each trial cost)."""
        return sum(proxy.calls for proxy in self._proxies.values())

    def reset(self, task: TaskDescription, obs: Observation, seed: int) -> None:
        if task.env_id not in self._proxies:
            self._proxies[task.env_id] = make_proxy(task)
        self.rng = np.random.default_rng(seed)
        self.correction.reset()
        self.planner = ContextPlanner(task, self._proxies[task.env_id], obs["goal"],
                                      self.correction if self.config.adapt else None, self.rng)
        self.construction_rewards: dict[Construction, float] = {}
        self.candidates = self.propose_constructions(task)
        self.plans: dict[Construction, SearchResult] = dict(
            zip(self.candidates, self.planner.search(self.candidates, self.config.control_search)))

    def propose_constructions(self, task: TaskDescription) -> list[Construction]:
        """The candidate constructions of this context, best first: the GFlowNet's top-k."""
        self.gflownet = train_gflownet(task.constructions, self.construction_reward, self.config.gflownet,
                                       seed=int(self.rng.integers(2 ** 31)), on_step=self.gflownet_callback)
        top, _ = self.gflownet.top_k(self.config.top_k)
        return [tuple(int(o) for o in c) for c in top]

    def construction_reward(self, constructions: np.ndarray) -> np.ndarray:
        """The best proxy reward the construction search finds for each construction (cached)."""
        keys = [tuple(int(o) for o in c) for c in constructions]
        new = list(dict.fromkeys(k for k in keys if k not in self.construction_rewards))
        if new:
            results = self.planner.search(new, self.config.construction_search, corrected=False)
            self.construction_rewards.update((k, r.best_reward) for k, r in zip(new, results))
        return np.array([self.construction_rewards[k] for k in keys])

    def act(self, obs: Observation) -> Action:
        # max() keeps the first of equal values: ties go to the better-ranked candidate.
        construction = max(self.candidates, key=lambda c: self.plans[c].value)
        return self.planner.action(construction, self.plans[construction].unit)

    def observe(self, action: Action, reward: float, outcome_xy: np.ndarray, obs: Observation) -> None:
        construction = tuple(int(o) for o in action["tools"])
        self.planner.record_trial(construction, action, reward, self.plans[construction])
        if float(np.asarray(obs["trials_left"]).reshape(-1)[0]) == 0:  # no plan is needed after the last trial
            return
        config = self.config
        around = None if config.replan_radius is None else [self.plans[construction].unit]
        self.plans[construction] = self.planner.search([construction], config.replan_search, around=around,
                                                       radius=config.replan_radius or 0.5)[0]


class PhyPlanNoAdaptAgent(PhyPlanAgent):
    """PhyPlan-NoAdapt (Fig. 11): PhyPlan without the GP correction."""

    def __init__(self):
        super().__init__(PhyPlanConfig(adapt=False))


class PhyPlanConvMCTSAgent(PhyPlanAgent):
    """PhyPlan-ConvMCTS (Fig. 12): PhyPlan with mean backup instead of softmax weighting."""

    def __init__(self):
        defaults = PhyPlanConfig()
        super().__init__(PhyPlanConfig(**{name: dataclasses.replace(getattr(defaults, name), backup="mean")
                                          for name in ("control_search", "replan_search", "construction_search")}))
