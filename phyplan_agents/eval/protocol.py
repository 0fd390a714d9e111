"""The agent protocol: what every PhyPlan agent implements and what the harness checks.

An agent plays one context (goal) at a time:

1. ``reset(task, obs, seed)`` when a new context starts;
2. ``act(obs) -> action`` before each real trial;
3. ``observe(action, reward, outcome_xy, obs)`` after it, with the commanded action (its controls
   clipped to their bounds), the reward and the outcome xy, never the env's ``info`` (which holds
   the true physical parameters and the controls as executed);
4. optionally ``diagnostics() -> {name: number or text}`` once the context is over (e.g. ``fallbacks``,
   replies an LLM agent had to replace); the harness records it with the context.

Training agents also implement ``fit(task_id, budget, seed, make_env)``, run once before the
evaluation. Capabilities are declared as data (:class:`AgentCapabilities`), in the style of
stable-baselines3's ``supported_action_spaces``; the harness checks them and raises
:class:`AgentProtocolError` when an agent breaks them.
"""
from __future__ import annotations

import abc
import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from phyplan_envs.description import ParsedAction, TaskDescription, parse_action

#: The env's observation: ``goal``, ``object_start``, ``last_outcome``, ``last_reward``, ``trials_left``.
Observation = dict[str, np.ndarray]
#: The env's action: ``{"tools": int array, "controls": float array in physical units}``.
Action = dict[str, np.ndarray]
#: One figure of :meth:`Agent.diagnostics`: a number, or a short text (a file path) or None.
Diagnostic = int | float | str | None
#: Builds a real environment of the task being fitted (keyword arguments go to ``gym.make``).
EnvFactory = Callable[..., gym.Env]


class AgentProtocolError(Exception):
    """An agent broke the evaluation protocol (declared capabilities, action format, trial budget)."""


@dataclasses.dataclass(frozen=True)
class AgentCapabilities:
    """What an agent declares about itself; the harness holds it to this.

    :param chooses_tools: the agent picks the construction (tools and material choices) itself.
        When False it must play the task's ``reference_construction`` on every trial and only
        choose the controls (the paper's "control-selector" baselines).
    :param trains: the agent implements :meth:`Agent.fit`, run once per (task, seed) before the
        evaluation with a budget of real trials of its own.
    """

    chooses_tools: bool
    trains: bool = False


class Agent(abc.ABC):
    """Base class of every agent the harness evaluates.

    Subclasses set :attr:`capabilities` and implement :meth:`reset` and :meth:`act`; they may
    override :meth:`observe` (feedback after each trial) and, when ``capabilities.trains``,
    :meth:`fit`. An agent with a proxy simulator adds the number of proxy calls it makes to
    :attr:`proxy_calls`; the harness records how many each trial cost. An agent that keeps its
    hyperparameters in a dataclass attribute ``config`` has it recorded in each result file, and
    hashed (:mod:`phyplan_agents.eval.configuration`); one that loads trained parameters it ships
    lists their files in :meth:`weights`, whose digest is recorded and hashed too.
    """

    capabilities: ClassVar[AgentCapabilities]
    proxy_calls: int = 0

    def fit(self, task_id: str, budget: int, seed: int, make_env: EnvFactory) -> dict[str, Any] | None:
        """Train before the evaluation, spending at most ``budget`` real trials.

        May return a record of the model it trained or loaded (:func:`check_fit_record`), which the
        unit's result file keeps: an agent that loads a model trained earlier says so there, with
        the code and the real trials that trained it.

        :param task_id: the env id, e.g. ``"phyplan/Launch-v0"``.
        :param budget: real trials (``env.step`` calls) the training may spend in total.
        :param seed: the evaluation seed; derive every random number of the training from it.
        :param make_env: builds real envs of the task; every ``step`` of any env is counted.
        """
        raise NotImplementedError(f"{type(self).__name__} declares trains=True but does not implement fit()")

    @abc.abstractmethod
    def reset(self, task: TaskDescription, obs: Observation, seed: int) -> None:
        """Start a new context: the public task description, the first observation and a seed.

        The seed is derived from (evaluation seed, task, split, context index), so a context's
        result does not depend on which contexts ran before it.
        """

    @abc.abstractmethod
    def act(self, obs: Observation) -> Action:
        """The action of the next real trial."""

    def observe(self, action: Action, reward: float, outcome_xy: np.ndarray, obs: Observation) -> None:
        """Feedback after a real trial: the action as commanded (controls clipped to their bounds),
        its reward, the outcome xy and the next observation. The default ignores it."""

    def weights(self) -> Sequence[Path]:
        """The files of trained parameters the agent loads (shipped models, pretrained networks).

        Their digest is part of the configuration hash, so results of retrained weights are never
        mixed with the old ones. Models the agent trains in ``fit`` are not listed here: each unit
        records its fit. The default: none.
        """
        return ()

    def diagnostics(self) -> dict[str, Diagnostic]:
        """Figures about the context just played (since the last ``reset``), e.g. ``{"fallbacks": 2}``.

        Called once at the end of each context; the harness records them in the result file and
        the leaderboard shows ``fallbacks``. Values are numbers, or short texts (a transcript's
        path) and ``None``. The default reports nothing.
        """
        return {}


def check_fit_record(value: Any, counted_trials: int) -> dict[str, Any] | None:
    """Check what ``fit()`` returned: None, or a JSON-ready dict with ``cached`` (bool: loaded, not
    trained now) and ``real_trials`` (the trials its training spent); a model trained now must have
    spent exactly the ``counted_trials`` the harness counted."""
    if value is None:
        return None
    if not isinstance(value, dict) or not isinstance(value.get("cached"), bool) or \
            isinstance(value.get("real_trials"), bool) or not isinstance(value.get("real_trials"), int):
        raise AgentProtocolError(f"fit() must return None or a dict with 'cached' (bool) and 'real_trials' (int), "
                         f"got {value!r}"[:300])
    if not value["cached"] and value["real_trials"] != counted_trials:
        raise AgentProtocolError(f"fit() says its model was trained now on {value['real_trials']} real trials, but it ran "
                         f"{counted_trials}")
    return value


def check_diagnostics(value: Any) -> dict[str, Diagnostic]:
    """Check what ``diagnostics()`` returned: a dict of names to finite numbers, texts or ``None``."""
    if not isinstance(value, dict) or not all(isinstance(key, str) for key in value):
        raise AgentProtocolError(f"diagnostics() must return a dict with str keys, got {value!r}")
    checked: dict[str, Diagnostic] = {}
    for key, item in value.items():
        if isinstance(item, np.generic):
            item = item.item()
        if isinstance(item, (int, float)) and not isinstance(item, bool) and not np.isfinite(item):
            raise AgentProtocolError(f"diagnostics()[{key!r}] must be a finite number, got {item!r}")
        if not (item is None or isinstance(item, (int, float, str))):
            raise AgentProtocolError(f"diagnostics()[{key!r}] must be a number, a str or None, got {item!r}")
        checked[key] = item
    return checked


def check_agent(agent: Any) -> AgentCapabilities:
    """Check that ``agent`` follows the protocol and return its declared capabilities."""
    if not isinstance(agent, Agent):
        raise AgentProtocolError(f"{type(agent).__name__} is not a phyplan_agents.Agent subclass")
    capabilities = getattr(type(agent), "capabilities", None)
    if not isinstance(capabilities, AgentCapabilities):
        raise AgentProtocolError(f"{type(agent).__name__}.capabilities must be an AgentCapabilities, "
                                 f"got {capabilities!r}")
    implements_fit = type(agent).fit is not Agent.fit
    if capabilities.trains != implements_fit:
        raise AgentProtocolError(
            f"{type(agent).__name__} declares trains={capabilities.trains} but "
            f"{'does not implement' if capabilities.trains else 'implements'} fit()")
    return capabilities


def check_action(task: TaskDescription, capabilities: AgentCapabilities, action: Any) -> ParsedAction:
    """Validate an agent's action for ``task`` against the env's format and the agent's capabilities."""
    try:
        parsed = parse_action(task, action)
    except ValueError as error:
        raise AgentProtocolError(f"malformed action: {error}") from None
    reference = tuple(task.reference_construction)
    if not capabilities.chooses_tools and parsed.construction != reference:
        raise AgentProtocolError(
            f"the agent declares chooses_tools=False, so it must play {task.name}'s reference construction "
            f"{reference}, but it returned tools {parsed.construction}")
    return parsed


class ConstructionControls:
    """The controls that matter for one construction: the space a control-only agent searches.

    :param task: the task's public description.
    :param construction: tool options per slot, then the material choice indices (the ``tools``
        entry of an action); defaults to the task's reference construction.
    """

    def __init__(self, task: TaskDescription, construction: tuple[int, ...] | None = None):
        try:
            construction = task.constructions.check(task.reference_construction if construction is None
                                                    else construction)
        except ValueError as error:
            raise ValueError(f"{task.name}: {error}") from None
        self.task = task
        self.construction = construction
        layout = task.layout
        self.indices = layout.used_by(construction)
        self.names = tuple(layout.names[i] for i in self.indices)
        self.low = layout.low[list(self.indices)]
        self.high = layout.high[list(self.indices)]

    @property
    def dim(self) -> int:
        return len(self.indices)

    def action(self, values: np.ndarray) -> Action:
        """The full env action with ``values`` (one per used control, physical units) filled in."""
        values = np.asarray(values, dtype=float)
        if values.shape != (self.dim,):
            raise ValueError(f"{self.task.name}: expected {self.dim} control values {self.names}, "
                             f"got shape {values.shape}")
        # Controls the construction ignores still need a value: their mid-range, a visible "don't care".
        controls = self.task.layout.fill(values, self.indices)
        return {"tools": np.array(self.construction, dtype=np.int64), "controls": controls}

    def sample(self, rng: np.random.Generator) -> Action:
        """An action with every used control uniform within its bounds."""
        return self.action(rng.uniform(self.low, self.high))
