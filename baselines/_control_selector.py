"""What the learning control-selector baselines (DQN, PPO, MBPO) share.

* :class:`UnitControls`: the reference construction's used controls as the cube [-1, 1]^d, with
  the same linear map as ``ReferenceTools`` + ``RescaleAction(env, -1, 1)``, so networks, GPs and
  SB3 policies all work in one normalised space.
* :func:`collect_random_samples`: uniform random trials through ``make_env``, one fresh context
  (goal) per trial: the "random (context, action, reward) samples" of PHYRE's DQN.
* :class:`GPUCB`: the GP-UCB correction of docs/algorithms.md section 3 (PhyPlan's own
  ``RewardCorrection``) around a reward model, for controls in [-1, 1].
* :class:`SelectorConfig`, :class:`GPUCBSelectorConfig`: the config fields (and their checks) the
  three configs share.
* :class:`ModelCache`: trained models on disk per (agent, task, seed, config, samples), written
  atomically, so a rerun (more contexts, ``--force``, a refit after a crash) loads instead of training.
* :class:`LearnedControlSelector`: their common base: ``fit`` spends at most the budget (or loads
  the cache), ``reset`` checks the agent was fitted on this task.
"""
from __future__ import annotations

import abc
import dataclasses
import hashlib
import json
import math
import os
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from phyplan_envs.files import atomic_path, cache_dir
from phyplan_envs import TASKS
from phyplan_agents import Action, Agent, AgentCapabilities, ConstructionControls, EnvFactory, Observation, \
    TaskDescription
from phyplan_agents.phyplan.planning import RewardCorrection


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


class GPUCB:
    """GP-UCB around a reward model, on the reference construction, one context at a time.

    A GP of the residual ``R_real - R_model`` over this context's trials, refitted after each,
    turns the model's reward into the optimistic score ``R_model + mu + beta^(1/2) sigma``; before
    the first trial the score is the model's reward. It is PhyPlan's ``RewardCorrection`` (the same
    GP and rule), fed controls mapped from [-1, 1] to the unit cube it expects. DQN's model is its
    Q network; PPO has none (``R_model = 0``), so its GP models the rewards themselves.

    :param beta_sqrt: the exploration weight beta^(1/2) on the GP's standard deviation.
    :param iterations: Adam steps of the GP's hyperparameter fit after each trial.
    """

    def __init__(self, beta_sqrt: float, iterations: int):
        self._correction = RewardCorrection(beta_sqrt, iterations)
        self._construction: tuple[int, ...] = ()

    def reset(self, controls: UnitControls) -> None:
        """Start a context played with ``controls``' construction: forget the previous one's trials."""
        self._correction.reset()
        self._construction = controls.physical.construction

    def add(self, unit_controls: np.ndarray, real_reward: float, model_reward: float) -> None:
        """Record a trial (normalised controls, real and modelled reward) and refit the GP."""
        self._correction.add(self._construction, (np.asarray(unit_controls) + 1.0) / 2.0, real_reward, model_reward)

    def scores(self, unit_controls: np.ndarray, model_rewards: np.ndarray) -> np.ndarray:
        """``R_model + mu + beta^(1/2) sigma`` of candidates (n, d) with model rewards (n,)."""
        bonus = self._correction.ucb_terms(self._construction, (np.asarray(unit_controls) + 1.0) / 2.0)
        return np.asarray(model_rewards, dtype=float) + bonus


def default_cache_dir() -> Path | None:
    """``$PHYPLAN_MODEL_CACHE`` (``off`` disables caching), else ``models`` in phyplan's cache folder
    (``$PHYPLAN_CACHE_DIR``, else ``~/.cache/phyplan``)."""
    setting = os.environ.get("PHYPLAN_MODEL_CACHE")
    if setting is not None:
        return None if setting.strip().lower() in ("", "off", "0", "none") else Path(setting).expanduser()
    return cache_dir() / "models"


@dataclasses.dataclass
class SelectorConfig:
    """The config fields every learned control selector has; a subclass's ``__post_init__`` calls
    ``super().__post_init__()`` and then checks its own fields (:func:`check_numbers`)."""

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
    controls by the model's reward plus the :class:`GPUCB` bonus."""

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
        check_numbers(self, positive=("candidates",), non_negative=("ucb_beta_sqrt", "gp_iterations"))
        check_reward_floor(self)


class ModelCache:
    """Trained models of one agent, one file per (task, seed, configuration fingerprint).

    :param directory: the cache folder; ``None`` disables the cache (nothing is read or written).
    :param agent: the agent's folder name inside it, e.g. ``"dqn"``.
    """

    def __init__(self, directory: str | os.PathLike | None, agent: str):
        self.directory = None if directory is None else Path(directory)
        self.agent = agent

    def path(self, task_id: str, seed: int, fingerprint: dict[str, Any], suffix: str) -> Path | None:
        """Where the model of this fit lives (``None`` when caching is off). ``fingerprint`` holds
        everything that changes the trained model: the config and the number of real samples."""
        if self.directory is None:
            return None
        digest = hashlib.sha256(json.dumps(fingerprint, sort_keys=True, default=str).encode()).hexdigest()[:16]
        return self.directory / self.agent / task_id.replace("/", "_") / f"seed{seed}-{digest}{suffix}"

    @staticmethod
    def write(path: Path | None, write_to: Callable[[Path], None]) -> None:
        """Write a model with ``write_to(temporary_path)``, then move it into place atomically, so
        a reader never sees half a file (two processes fitting the same model just race to it).
        The cache only saves time: a model that cannot be written (a folder that cannot be created,
        a full disk) is a warning, not a failed fit."""
        if path is None:
            return
        try:
            with atomic_path(path) as temporary:
                write_to(temporary)
        except OSError as error:
            warnings.warn(f"not caching the trained model: {error}", stacklevel=2)


def fingerprint_of(config: Any, samples: int, version: int = 1, task: dict[str, Any] | None = None) -> dict[str, Any]:
    """What identifies a trained model: the config's fields (less where it is cached and the fields that
    only act within a context, ``in_context_fields``), the real samples it was trained on, the version of
    the agent's training and file format, and what of the task it was trained on may be revised
    (:func:`task_fingerprint_of`)."""
    ignored = {"cache_dir", *config.in_context_fields}
    fields = {key: value for key, value in dataclasses.asdict(config).items() if key not in ignored}
    return {"config": fields, "real_samples": samples, "version": version, "task": task or {}}


def task_fingerprint_of(task_id: str) -> dict[str, Any]:
    """The parts of a registered task (e.g. ``"phyplan/Launch-v0"``) that have been revised without a
    new env version: the reference construction a control-only agent trains on, and the goal
    distribution its training contexts are drawn from (Ricochet's changed, ``docs/tasks.md``)."""
    task = TASKS[gym.spec(task_id).kwargs["task"]]
    return {"construction": list(task.reference_construction), "goal": dataclasses.asdict(task.goal)}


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

    def fit(self, task_id: str, budget: int, seed: int, make_env: EnvFactory) -> None:
        """Train on ``min(config.real_samples, budget)`` real trials, or load that model from the cache."""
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
        if path is not None and path.exists():
            self.load(path)
        else:
            self.train(make_env, samples, seed)
            cache.write(path, self.save)
        self.task_id = task_id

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


def check_numbers(config: Any, positive: tuple[str, ...] = (), non_negative: tuple[str, ...] = ()) -> None:
    """Raise ``ValueError`` naming the field and the value when a config field is out of range; a field
    whose default is an int must be an int."""
    fields = config.__dataclass_fields__
    for name in positive + non_negative:
        value = getattr(config, name)
        integer = type(fields[name].default) is int
        wrong_type = isinstance(value, bool) or not isinstance(value, int if integer else (int, float))
        if wrong_type or not (value > 0 if name in positive else value >= 0):  # NaN is out of range too
            kind = ("positive" if name in positive else "non-negative") + (" integer" if integer else " number")
            raise ValueError(f"{type(config).__name__}.{name} must be a {kind}, got {value!r}")


def check_reward_floor(config: Any) -> None:
    """The reward floor must be a finite number below the best reward, 1."""
    floor = config.reward_floor
    if isinstance(floor, bool) or not isinstance(floor, (int, float)) or not math.isfinite(floor) or floor >= 1.0:
        raise ValueError(f"{type(config).__name__}.reward_floor must be a finite number below 1 (the best reward), "
                         f"got {floor!r}")
