"""Views of the hybrid action space for the RL ecosystem (stable-baselines3 and friends).

* :class:`ReferenceTools`: the task's reference construction is fixed; the action is a Box of only
  the controls that construction uses, in physical units (compose with ``RescaleAction``).
* :class:`DiscreteActions`: ``Discrete(n)`` over ``n`` fixed, seeded candidate actions (DQN).
* :class:`HybridBox`: one Box in [-1, 1] for the whole hybrid space: a dimension per tool entry
  decodes the option, the rest are the controls rescaled to their bounds (PPO / SAC learn tools
  and controls together).
"""
from __future__ import annotations

from typing import Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from phyplan_envs.description import TaskDescription


def _description(env: gym.Env) -> TaskDescription:
    return env.unwrapped.description


class ReferenceTools(gym.ActionWrapper, gym.utils.RecordConstructorArgs):
    """Fix a construction (the task's reference one by default); act on its controls only.

    The action is a ``Box`` over the controls the construction uses (see
    ``ControlLayout.used_by``), in physical units; unused controls are set to the middle of their
    range. ``gymnasium.wrappers.RescaleAction(env, np.float32(-1), np.float32(1))`` normalises it
    (float32 bounds, as the Box is: Python floats make Gymnasium warn that it lowers their precision).

    :param env: a PhyPlan environment.
    :param construction: tool options per slot, then material choice indices; default the
        task's reference construction.
    """

    def __init__(self, env: gym.Env, construction: Sequence[int] | None = None):
        gym.utils.RecordConstructorArgs.__init__(self, construction=construction)
        gym.ActionWrapper.__init__(self, env)
        description = _description(env)
        construction = description.constructions.check(
            description.reference_construction if construction is None else construction)
        self.construction = np.array(construction, dtype=np.int64)
        layout = description.layout
        self.control_indices = np.array(layout.used_by(construction), dtype=np.int64)
        self.control_names = tuple(layout.names[i] for i in self.control_indices)
        self._layout = layout
        full = env.action_space["controls"]
        self.action_space = spaces.Box(full.low[self.control_indices], full.high[self.control_indices],
                                       dtype=np.float32)

    def action(self, action):
        return {"tools": self.construction.copy(), "controls": self._layout.fill(action, self.control_indices)}


class DiscreteActions(gym.ActionWrapper, gym.utils.RecordConstructorArgs):
    """``Discrete(n)``: action ``k`` is the ``k``-th of ``n`` fixed candidate actions drawn with ``seed``.

    :param env: a PhyPlan environment.
    :param n: number of candidate actions.
    :param seed: seed of the candidate draw (the candidates are part of the experiment definition).
    :param construction: ``"reference"`` (default: the reference construction, random controls),
        ``"any"`` (random valid constructions too) or an explicit construction.
    """

    def __init__(self, env: gym.Env, n: int = 1000, seed: int = 0,
                 construction: str | Sequence[int] = "reference"):
        gym.utils.RecordConstructorArgs.__init__(self, n=n, seed=seed, construction=construction)
        gym.ActionWrapper.__init__(self, env)
        if n < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        description = _description(env)
        rng = np.random.default_rng(seed)
        if isinstance(construction, str) and construction not in ("reference", "any"):
            raise ValueError(f"construction must be 'reference', 'any' or a sequence, got {construction!r}")
        random_tools = isinstance(construction, str) and construction == "any"
        constructions = description.constructions
        fixed = np.array(constructions.check(description.reference_construction if isinstance(construction, str)
                                             else construction), dtype=np.int64)
        layout = description.layout
        self.candidates = []
        for _ in range(n):
            tools = constructions.sample(rng) if random_tools else fixed.copy()
            controls = rng.uniform(layout.low, layout.high)
            self.candidates.append({"tools": tools, "controls": controls})
        self.action_space = spaces.Discrete(n)

    def action(self, action):
        candidate = self.candidates[int(action)]
        return {"tools": candidate["tools"].copy(), "controls": candidate["controls"].copy()}


class HybridBox(gym.ActionWrapper, gym.utils.RecordConstructorArgs):
    """The whole hybrid action as one ``Box(-1, 1)``.

    The first ``len(tools)`` dimensions choose tool entries: ``x`` in [-1, 1] maps to option
    ``floor((x + 1) / 2 * n)`` (clipped to ``n - 1``); the remaining dimensions are the controls,
    mapped linearly from [-1, 1] to their physical bounds.
    """

    def __init__(self, env: gym.Env):
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.ActionWrapper.__init__(self, env)
        description = _description(env)
        self._nvec = np.array(description.constructions.option_counts, dtype=np.int64)
        self._layout = description.layout
        size = len(self._nvec) + len(self._layout.controls)
        self.action_space = spaces.Box(-1.0, 1.0, (size,), np.float32)

    def action(self, action):
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {action.shape}")
        bad = np.flatnonzero(~np.isfinite(action))
        if bad.size:
            raise ValueError(f"action[{bad[0]}] is {action[bad[0]]}")
        action = np.clip(action, -1.0, 1.0)
        n_tools = len(self._nvec)
        tools = np.minimum(np.floor((action[:n_tools] + 1.0) / 2.0 * self._nvec), self._nvec - 1).astype(np.int64)
        return {"tools": tools, "controls": self._layout.from_signed(action[n_tools:])}
