"""Random baselines: the paper's Random (uniform controls on the reference construction) and a variant
that also draws the construction.

Neither learns from feedback: every trial is an independent uniform draw, which makes them the
floor every other agent must beat (paper Table 1, "Random").

Run one on the benchmark::

    phyplan-eval --agent random --task Launch --contexts 20
    phyplan-eval --agent random-tools --task Bridge --contexts 20
"""
from __future__ import annotations

import numpy as np

from phyplan_agents import Action, Agent, AgentCapabilities, ConstructionControls, Observation, TaskDescription


class RandomAgent(Agent):
    """Uniform random controls on the task's reference construction (a control selector)."""

    capabilities = AgentCapabilities(chooses_tools=False)

    def reset(self, task: TaskDescription, obs: Observation, seed: int) -> None:
        self.rng = np.random.default_rng(seed)
        self.controls = ConstructionControls(task)

    def act(self, obs: Observation) -> Action:
        return self.controls.sample(self.rng)


class RandomToolsAgent(Agent):
    """A uniformly random valid construction and uniform random controls for it, every trial."""

    capabilities = AgentCapabilities(chooses_tools=True)

    def reset(self, task: TaskDescription, obs: Observation, seed: int) -> None:
        self.rng = np.random.default_rng(seed)
        self.task = task

    def act(self, obs: Observation) -> Action:
        construction = tuple(self.task.constructions.sample(self.rng).tolist())  # uniform over valid ones
        return ConstructionControls(self.task, construction).sample(self.rng)
