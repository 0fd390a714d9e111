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

The ablations are the same agent with another :class:`PhyPlanConfig`, one class per registered
row, each setting ``preset``: NoAdapt (GP off: the same searches on the raw proxy, replanned with
fresh randomness after each trial), ConvMCTS (mean backup in all three searches), Algorithm 1 as
written, the authors' released search, and each of our additions (:data:`ADDITIONS`) switched off
alone. ``docs/phyplan.md`` says how each row differs from the paper.

The robustness variants mix settings into a config: :class:`RobustPlanning` scores the plans by
their expected proxy reward under the execution error the description declares
(:mod:`~phyplan_agents.phyplan.planning.robust`), :class:`ScatterAwareGP` repairs the reward GP
(each trial's noise the reward scatter the proxy predicts there); ``docs/phyplan.md``, "Adaptation
and robustness", says why and what each is worth.

Run it::

    phyplan-eval --agent phyplan --task all --contexts 20
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import ClassVar

import numpy as np

from phyplan_agents.common.gp_ucb import ResidualPrior, RewardCorrection, ScatterAwareCorrection
from phyplan_agents.phyplan.planning import ConstructionGFlowNet, GFlowNetConfig, MCTSConfig, SearchResult, \
    train_gflownet
from phyplan_agents.phyplan.planning.planner import Construction, ContextPlanner
from phyplan_agents.phyplan.planning.robust import ControlScorer, RobustScoring
from phyplan_agents.eval.protocol import Action, Agent, AgentCapabilities, Observation
from phyplan_agents.phyplan.pinn.storage import skill_files
from phyplan_agents.phyplan.proxy import Proxy, make_proxy
from phyplan_envs.description import TaskDescription


#: Searches that plan the controls to play (the GFlowNet's construction search only scores).
_PLAN_SEARCHES = ("control_search", "replan_search")
_ALL_SEARCHES = ("control_search", "replan_search", "construction_search")


@dataclasses.dataclass(frozen=True)
class PhyPlanConfig:
    """PhyPlan's settings: the paper's where it gives them, plus our additions to its Algorithm 1.

    ``PhyPlanConfig()`` is the ``phyplan`` agent; the classmethods are the ablations, and
    :meth:`without` switches any of our additions (:data:`ADDITIONS`) off.

    :param adapt: correct the proxy rewards by the GP of the real trials (False: PhyPlan-NoAdapt).
    :param control_search: the MCTS planning each candidate's controls at ``reset``: the paper's
        (D = 20, K = 25, c = 0.7, softmax backup) with all our additions: 4 random completions per
        UCB pick, each dimension decided by value, ``keep_best`` and one refinement pass (see
        :class:`~phyplan_agents.phyplan.planning.mcts.MCTSConfig`).
    :param construction_search: the MCTS whose best proxy reward is the GFlowNet's reward of a
        construction (GP off); coarser than ``control_search`` (D = 10, K = 11, one completion)
        because it runs for every construction the GFlowNet samples; decided by value.
    :param replan_search: the MCTS planning a construction again after each of its trials: as
        ``control_search`` without the refinement pass.
    :param replan_radius: that search covers +- this fraction of each control's range around the
        construction's previous plan (where its GP has learnt most; half the proxy calls of a full
        search with refinement); None: the whole range (the paper).
    :param gflownet: the GFlowNet's training.
    :param top_k: candidate constructions taken from the GFlowNet (the paper: 3).
    :param beta_sqrt: GP-UCB's beta^(1/2) (the paper: 0.5).
    :param gp_iterations: Adam steps of each refit of a residual GP.
    """

    adapt: bool = True
    control_search: MCTSConfig = MCTSConfig(completions=4, decide_by="value", keep_best=True, refinements=1)
    construction_search: MCTSConfig = MCTSConfig(divisions=10, iterations=11, decide_by="value")
    replan_search: MCTSConfig = MCTSConfig(completions=4, decide_by="value", keep_best=True)
    replan_radius: float | None = 0.1
    gflownet: GFlowNetConfig = GFlowNetConfig()
    top_k: int = 3
    beta_sqrt: float = 0.5
    gp_iterations: int = 40

    def without(self, *additions: str) -> PhyPlanConfig:
        """This configuration with the named additions of ours switched off (keys of :data:`ADDITIONS`)."""
        unknown = [name for name in additions if name not in ADDITIONS]
        if unknown:
            raise ValueError(f"unknown addition(s) {unknown}; the additions are {list(ADDITIONS)}")
        config = self
        for name in additions:
            config = ADDITIONS[name](config)
        return config

    def with_searches(self, names: tuple[str, ...] = _ALL_SEARCHES, **changes) -> PhyPlanConfig:
        """This configuration with ``changes`` made to the MCTS configs named ``names``."""
        return dataclasses.replace(self, **{name: dataclasses.replace(getattr(self, name), **changes)
                                            for name in names})

    @property
    def plan_scoring(self) -> RobustScoring | None:
        """How the plans to play are scored under the declared execution error; None: as commanded
        (PhyPlan's; :class:`RobustPlanning` sets it)."""
        return None

    @property
    def scatter_scoring(self) -> RobustScoring | None:
        """The perturbations that give a trial's predicted reward scatter to the reward correction;
        None: it reads none (the paper's GP; :class:`ScatterAwareGP` sets it)."""
        return None

    def reward_correction(self) -> RewardCorrection:
        """The reward correction of a context (the paper's residual GP; :class:`ScatterAwareGP`: its repair)."""
        return RewardCorrection(self.beta_sqrt, self.gp_iterations)

    @classmethod
    def no_adapt(cls) -> PhyPlanConfig:
        """PhyPlan-NoAdapt (Fig. 11): the same searches on the raw proxy, no GP correction."""
        return cls(adapt=False)

    @classmethod
    def conventional_mcts(cls) -> PhyPlanConfig:
        """PhyPlan-ConvMCTS (Fig. 12): mean backup instead of softmax weighting, in all three searches."""
        return cls().with_searches(backup="mean")

    @classmethod
    def paper_mcts(cls) -> PhyPlanConfig:
        """Algorithm 1 as written in every search (:meth:`MCTSConfig.paper`: one completion per pick,
        UCB decision, no keep-best, no refinement; the construction search at the paper's D and K
        too) and replanning over the whole range: none of our additions."""
        paper = MCTSConfig.paper()
        return cls(control_search=paper, construction_search=paper, replan_search=paper, replan_radius=None)

    @classmethod
    def authors_code(cls) -> PhyPlanConfig:
        """The authors' released search (:meth:`MCTSConfig.authors_code`) in every search, replanning
        over the whole range. Their GP (scikit-learn, constant x RBF, 9 restarts) and their 5 trials on
        each of the top 3 are not reproduced: the GP is ours and the 5 trials are shared."""
        authors = MCTSConfig.authors_code()
        return cls(control_search=authors, construction_search=authors, replan_search=authors, replan_radius=None)


#: Our additions to Algorithm 1 in PhyPlan's searches, by name, each with the function that switches
#: it off (``docs/phyplan.md`` says why each is there and what it is worth).
ADDITIONS: dict[str, Callable[[PhyPlanConfig], PhyPlanConfig]] = {
    # return the search's decision, not its best evaluation when that is better
    "keep_best": lambda config: config.with_searches(_PLAN_SEARCHES, keep_best=False),
    # no finer search around the decision at reset
    "refinement": lambda config: config.with_searches(_PLAN_SEARCHES, refinements=0),
    # replan after a trial over each control's whole range, not +- replan_radius around the plan
    "local_replan": lambda config: dataclasses.replace(config, replan_radius=None),
    # one random completion per UCB pick instead of 4
    "completions": lambda config: config.with_searches(_PLAN_SEARCHES, completions=1),
    # fix each dimension at its arm of highest UCB (line 19), not of highest value, in every search
    "value_decision": lambda config: config.with_searches(decide_by="ucb"),
}


@dataclasses.dataclass(frozen=True)
class RobustPlanning:
    """Settings mixed into a PhyPlan config (first base): its plans are scored under the declared
    execution error (:class:`~phyplan_agents.phyplan.planning.robust.ControlScorer`).

    :param robustness: the robust score's settings.
    """

    robustness: RobustScoring = RobustScoring()

    @property
    def plan_scoring(self) -> RobustScoring | None:
        return self.robustness


@dataclasses.dataclass(frozen=True)
class ScatterAwareGP:
    """Settings mixed into a PhyPlan config (first base): its reward GP is the paper's repaired
    (:class:`~phyplan_agents.common.gp_ucb.ScatterAwareCorrection`), each trial's noise the reward
    scatter the proxy predicts at its action under the declared execution error.

    :param residuals: the prior of the reward residuals.
    :param scatter_perturbations: the perturbed executions that estimate a trial's scatter (those of
        the robust score where the plans are scored robustly).
    """

    residuals: ResidualPrior = ResidualPrior()
    scatter_perturbations: int = 16

    def __post_init__(self):
        try:  # the robust score's rule for K
            RobustScoring(perturbations=self.scatter_perturbations)
        except ValueError as error:
            raise ValueError(f"{type(self).__name__}.scatter_perturbations is K of the scatter's perturbations: "
                             f"{error}") from None

    @property
    def scatter_scoring(self) -> RobustScoring | None:
        return self.plan_scoring or RobustScoring(perturbations=self.scatter_perturbations)

    def reward_correction(self) -> RewardCorrection:
        return ScatterAwareCorrection(self.beta_sqrt, self.residuals)


@dataclasses.dataclass(frozen=True)
class RobustPhyPlanConfig(RobustPlanning, PhyPlanConfig):
    """PhyPlan's settings with its plans scored under the declared execution error."""


@dataclasses.dataclass(frozen=True)
class ScatterAwarePhyPlanConfig(ScatterAwareGP, PhyPlanConfig):
    """PhyPlan's settings with the repaired reward GP (plans scored as commanded)."""


@dataclasses.dataclass(frozen=True)
class RobustScatterAwarePhyPlanConfig(RobustPlanning, ScatterAwareGP, PhyPlanConfig):
    """PhyPlan's settings with robust plans and the repaired reward GP."""


class PhyPlanAgent(Agent):
    """PhyPlan: chooses the construction (GFlowNet top-k) and its controls (MCTS + GP-UCB).

    :param config: see :class:`PhyPlanConfig`; default: the class's ``preset``.

    ``gflownet_callback(step, model)``, if set, runs after every GFlowNet training step (the
    figures script records the construction distribution with it).
    """

    capabilities = AgentCapabilities(chooses_tools=True)
    #: The configuration the agent is built with when none is given (each ablation's class sets its own).
    preset: ClassVar[PhyPlanConfig] = PhyPlanConfig()

    def __init__(self, config: PhyPlanConfig | None = None):
        self.config = self.preset if config is None else config
        self.gflownet_callback: Callable[[int, ConstructionGFlowNet], None] | None = None
        self.correction = self.config.reward_correction()
        #: The proxy of each task seen, by env id, built at its first context (a caller may place its own).
        self.proxies: dict[str, Proxy] = {}

    @property
    def proxy_calls(self) -> int:
        """Proxy-simulator calls made so far (the harness records how many each trial cost)."""
        return sum(proxy.calls for proxy in self.proxies.values())

    def weights(self) -> tuple[Path, ...]:
        """The shipped skill models the proxies it builds load (hashed into its configuration)."""
        return skill_files()

    def reset(self, task: TaskDescription, obs: Observation, seed: int) -> None:
        if task.env_id not in self.proxies:
            self.proxies[task.env_id] = make_proxy(task)
        self.rng = np.random.default_rng(seed)
        self.correction.reset()
        config = self.config
        scorer = ControlScorer(task, config.plan_scoring or (config.scatter_scoring if config.adapt else None), self.rng)
        self.planner = ContextPlanner(task, self.proxies[task.env_id], obs["goal"],
                                      self.correction if config.adapt else None, self.rng, scorer,
                                      robust_plans=config.plan_scoring is not None)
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
        keys = list(map(tuple, np.asarray(constructions).tolist()))  # Python ints: a round has thousands of rows
        new = list(dict.fromkeys(k for k in keys if k not in self.construction_rewards))
        if new:
            scoring = self.config.plan_scoring
            results = self.planner.search(new, self.config.construction_search, corrected=False,
                                          robust=scoring is not None and scoring.construction_search)
            self.construction_rewards.update((k, r.best_reward) for k, r in zip(new, results))
        return np.array([self.construction_rewards[k] for k in keys])

    def act(self, obs: Observation) -> Action:
        # max() keeps the first of equal values: ties go to the better-ranked candidate.
        construction = max(self.candidates, key=lambda c: self.plans[c].value)
        return self.planner.action(construction, self.plans[construction].unit)

    def observe(self, action: Action, reward: float, outcome_xy: np.ndarray, obs: Observation) -> None:
        # After the last trial nothing is planned again, so its GP refit (the costliest part of an
        # observe) would never be read.
        if float(np.asarray(obs["trials_left"]).reshape(-1)[0]) == 0:
            return
        construction = tuple(int(o) for o in action["tools"])
        self.planner.record_trial(construction, action, reward, self.plans[construction])
        config = self.config
        around = None if config.replan_radius is None else [self.plans[construction].unit]
        self.plans[construction] = self.planner.search([construction], config.replan_search, around=around,
                                                       radius=config.replan_radius or 0.5)[0]


class PhyPlanNoAdaptAgent(PhyPlanAgent):
    """PhyPlan-NoAdapt (Fig. 11): PhyPlan without the GP correction."""

    preset = PhyPlanConfig.no_adapt()


class PhyPlanConvMCTSAgent(PhyPlanAgent):
    """PhyPlan-ConvMCTS (Fig. 12): PhyPlan with mean backup instead of softmax weighting."""

    preset = PhyPlanConfig.conventional_mcts()


class PhyPlanPaperMCTSAgent(PhyPlanAgent):
    """PhyPlan with Algorithm 1 as written in every search and none of our additions."""

    preset = PhyPlanConfig.paper_mcts()


class PhyPlanAuthorsAgent(PhyPlanAgent):
    """PhyPlan with the authors' released search (one depth-H tree, c = 1, early stop) in every search."""

    preset = PhyPlanConfig.authors_code()


class PhyPlanNoKeepBestAgent(PhyPlanAgent):
    """PhyPlan whose searches return their decision, not their best evaluation."""

    preset = PhyPlanConfig().without("keep_best")


class PhyPlanNoRefineAgent(PhyPlanAgent):
    """PhyPlan without the refinement pass of its plans at ``reset``."""

    preset = PhyPlanConfig().without("refinement")


class PhyPlanNoLocalReplanAgent(PhyPlanAgent):
    """PhyPlan replanning over each control's whole range after a trial."""

    preset = PhyPlanConfig().without("local_replan")


class PhyPlanOneCompletionAgent(PhyPlanAgent):
    """PhyPlan with one random completion per UCB pick (Algorithm 1's) instead of 4."""

    preset = PhyPlanConfig().without("completions")


class PhyPlanUCBDecisionAgent(PhyPlanAgent):
    """PhyPlan fixing each control dimension by UCB (Algorithm 1's line 19) instead of by value."""

    preset = PhyPlanConfig().without("value_decision")


class PhyPlanRobustAgent(PhyPlanAgent):
    """PhyPlan whose plans score the expected proxy reward under the declared execution error."""

    preset = RobustPhyPlanConfig()


class PhyPlanNoAdaptRobustAgent(PhyPlanAgent):
    """PhyPlan-NoAdapt whose plans score the expected proxy reward under the declared execution error."""

    preset = RobustPhyPlanConfig(adapt=False)


class PhyPlanRobustGPAgent(PhyPlanAgent):
    """PhyPlan with the repaired reward GP: each trial's noise is the proxy's predicted reward scatter."""

    preset = ScatterAwarePhyPlanConfig()


class PhyPlanRobustFullAgent(PhyPlanAgent):
    """PhyPlan with robust plans and the repaired reward GP."""

    preset = RobustScatterAwarePhyPlanConfig()
