"""What the learning control-selector baselines (DQN, PPO, MBPO) share.

* :class:`UnitControls`: the reference construction's used controls as the cube [-1, 1]^d, with
  the same linear map as ``ReferenceTools`` + ``RescaleAction(env, -1, 1)``, so networks, GPs and
  SB3 policies all work in one normalised space.
* :func:`collect_random_samples`: uniform random trials through ``make_env``, one fresh context
  (goal) per trial: the "random (context, action, reward) samples" of PHYRE's DQN.
* :class:`SelectorConfig`, :class:`GPUCBSelectorConfig`: the config fields (and their checks) the
  three configs share; DQN and PPO choose with :class:`~phyplan_agents.common.gp_ucb.GPUCB`, the
  GP-UCB correction of docs/algorithms.md section 3 (PhyPlan's own), for controls in [-1, 1].
* :class:`LearnedControlSelector`: their common base: ``fit`` spends at most the budget (or loads
  the :class:`~phyplan_agents.common.model_cache.ModelCache`), ``reset`` checks the agent was fitted
  on this task.
"""
from __future__ import annotations

import abc
import dataclasses
import time
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from phyplan_agents import Action, Agent, AgentCapabilities, ConstructionControls, EnvFactory, Observation, \
    TaskDescription
from phyplan_agents.common.checks import check_numbers
from phyplan_agents.common.model_cache import ModelCache, default_cache_dir, fingerprint_of, fit_record, \
    task_fingerprint_of


class UnitControls:
    """The used controls of the task's reference construction, each mapped linearly to [-1, 1]."""

    def __init__(self, task: TaskDescription):
        self.physical = ConstructionControls(task)  # the task's own reference construction, never hard-coded

    @property
    def dim(self) -> int:
        return self.physical.dim

    def action(self, unit: np.ndarray) -> Action:
        """The env action for normalised controls ``unit`` (clipped to [-1, 1])."""
        unit = np.clip(np.asarray(unit, dtype=float), -1.0, 1.0)
        return self.physical.action(self.physical.task.layout.from_signed(unit, self.physical.indices))

    def unit_of(self, action: Action) -> np.ndarray:
        """The normalised used controls of a full env action (e.g. the executed one ``observe`` gets)."""
        indices = self.physical.indices
        return self.physical.task.layout.to_signed(np.asarray(action["controls"], dtype=float)[list(indices)], indices)

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` uniform points of the cube, shape (n, dim)."""
        return rng.uniform(-1.0, 1.0, (n, self.dim))


def context_features(obs: Observation) -> np.ndarray:
    """What distinguishes one context from another: the goal xy (the object's start is fixed per task)."""
    return np.asarray(obs["goal"], dtype=float)


@dataclasses.dataclass(frozen=True)
class RealSamples:
    """Random real trials, one context each: arrays with one row per trial."""

    goals: np.ndarray  # (n, 2) context features
    actions: np.ndarray  # (n, d) normalised controls as executed
    rewards: np.ndarray  # (n,)
    outcomes: np.ndarray  # (n, 2) the object's final xy
    start_xy: np.ndarray  # (2,) the object's start, the same in every context of a task


def collect_random_samples(make_env: EnvFactory, n: int, seed: int) -> RealSamples:
    """``n`` real trials of uniform random controls on the reference construction, each in a new
    context drawn by the env's goal sampler (seeded with ``seed``)."""
    if not isinstance(n, int) or n < 1:
        raise ValueError(f"the number of real samples must be a positive integer, got {n!r}")
    env = make_env(max_trials=1)
    try:
        controls = UnitControls(env.unwrapped.description)
        rng = np.random.default_rng(seed)
        obs, _ = env.reset(seed=seed)
        rows: list[tuple[np.ndarray, np.ndarray, float, np.ndarray]] = []
        for _ in range(n):
            goal = context_features(obs)
            unit = controls.sample(rng, 1)[0]
            obs, reward, *_ = env.step(controls.action(unit))
            rows.append((goal, unit, float(reward), np.asarray(obs["last_outcome"], dtype=float)))
            obs, _ = env.reset()  # the next context: the env's own goal RNG, seeded above
        start_xy = np.asarray(obs["object_start"][:2], dtype=float)
    finally:
        env.close()
    goals, actions, rewards, outcomes = (np.array(column) for column in zip(*rows))
    return RealSamples(goals, actions, rewards, outcomes, start_xy)


@dataclasses.dataclass
class SelectorConfig:
    """The config fields every learned control selector has; a subclass's ``__post_init__`` calls
    ``super().__post_init__()`` and then checks its own fields
    (:func:`~phyplan_agents.common.checks.check_numbers`)."""

    cache_dir: str | Path | None = dataclasses.field(default_factory=default_cache_dir)
    """trained models are cached here per (task, seed, config); None: no cache"""

    #: Fields that only change how a trained model is used within a context, not the model: they are left
    #: out of the cache fingerprint, so variants that differ only in them share one trained model.
    in_context_fields: ClassVar[tuple[str, ...]] = ()

    def __post_init__(self):
        pass  # nothing to check: any path (or None) will do


@dataclasses.dataclass
class GPUCBSelectorConfig(SelectorConfig):
    """:class:`SelectorConfig` plus the in-context choice of DQN and PPO: the best of ``candidates``
    controls by the model's reward plus the :class:`~phyplan_agents.common.gp_ucb.GPUCB` bonus."""

    reward_floor: float = -1.0
    """rewards are raised to at least this before the model (and the GP) see them: the far misses of some
    tasks (rewards of -5 and below) would otherwise dominate the training loss, far from where the best
    actions are"""
    candidates: int = 1000
    """controls scored per trial (the paper's best-of-1000)"""
    ucb_beta_sqrt: float = 0.5
    """GP-UCB exploration weight beta^(1/2) on the GP's standard deviation (docs/algorithms.md section 3)"""
    gp_iterations: int = 40
    """Adam steps of the GP's hyperparameter fit after each trial (PhyPlan's default)"""

    in_context_fields: ClassVar[tuple[str, ...]] = ("candidates", "ucb_beta_sqrt", "gp_iterations")

    def __post_init__(self):
        super().__post_init__()
        # The reward floor must lie below the best reward, 1.
        check_numbers(self, positive=("candidates",), non_negative=("ucb_beta_sqrt", "gp_iterations"),
                      finite=("reward_floor",), below={"reward_floor": 1.0})


class LearnedControlSelector(Agent):
    """Base of the baselines that train on real samples, then choose controls of the reference construction.

    Subclasses set :attr:`cache_name` and implement :meth:`train` (spend exactly ``samples`` real
    trials), :meth:`save` and :meth:`load`; their config dataclass has a ``real_samples`` field
    (the paper's fit budget) and a ``cache_dir`` field.
    """

    capabilities = AgentCapabilities(chooses_tools=False, trains=True)
    cache_name: ClassVar[str]
    cache_suffix: ClassVar[str] = ".pt"
    #: Bump when ``train`` or the saved format changes, so cached models of the old code are not loaded.
    cache_version: ClassVar[int] = 1

    def __init__(self, config: Any):
        self.config = config
        self.task_id: str | None = None

    def fit(self, task_id: str, budget: int, seed: int, make_env: EnvFactory) -> dict[str, Any]:
        """Train on ``min(config.real_samples, budget)`` real trials, or load that model from the cache;
        returns the model's record (:mod:`phyplan_agents.common.model_cache`), ``cached`` added."""
        if not isinstance(budget, int) or budget < 1:
            raise ValueError(f"{type(self).__name__} trains on real samples: the fit budget must be a positive "
                             f"integer, got {budget!r}")
        samples = min(self.config.real_samples, budget)  # the harness's budget is the budget
        cache = ModelCache(self.config.cache_dir, self.cache_name)
        fingerprint = fingerprint_of(self.config, samples, self.cache_version, task_fingerprint_of(task_id))
        setting = getattr(make_env, "setting", "ideal")  # the harness's factory says which world it builds
        if setting != "ideal":  # a model trained in one setting is not another's
            fingerprint["setting"] = setting
        path = cache.path(task_id, seed, fingerprint, self.cache_suffix)
        record = cache.reusable(path, fingerprint)
        cached = record is not None
        if cached:
            self.load(path)
        else:
            start, cpu_start = time.perf_counter(), time.process_time()
            self.train(make_env, samples, seed)
            record = fit_record(fingerprint, samples, time.perf_counter() - start, time.process_time() - cpu_start)
            cache.write(path, self.save, record)
        self.task_id = task_id
        return {**record, "cached": cached}

    @abc.abstractmethod
    def train(self, make_env: EnvFactory, samples: int, seed: int) -> None:
        """Fit the model on exactly ``samples`` real trials of envs built by ``make_env``."""

    @abc.abstractmethod
    def save(self, path: Path) -> None:
        """Write the trained model to ``path``."""

    @abc.abstractmethod
    def load(self, path: Path) -> None:
        """Read a model :meth:`save` wrote."""

    def check_fitted_for(self, task: TaskDescription) -> UnitControls:
        """The controls of ``task``'s reference construction, once ``fit`` ran on this task."""
        if self.task_id is None:
            raise RuntimeError(f"{type(self).__name__}.fit() must run before the first context")
        if task.env_id != self.task_id:
            raise ValueError(f"{type(self).__name__} was fitted on {self.task_id}, not on {task.env_id}")
        return UnitControls(task)
