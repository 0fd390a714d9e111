"""MCTS Tool+Control selector (paper section 7): PhyPlan with its GFlowNet replaced by an outer MCTS
over the construction.

The outer tree decides the construction position by position (each slot's tool option, then each
material choice): a node is a partial construction, its children the valid options of the next
position. Each outer iteration (2, as in the original) descends by UCB to an unexpanded node and
expands it, scoring **every** child by one random valid completion of the remaining positions,
evaluated by the inner MCTS (PhyPlan's construction search on the proxy, GP off: its best proxy
reward); one expansion's children are searched together, in the same batched proxy calls. The
best-scoring complete construction then gets all the real trials, its controls planned by PhyPlan's
MCTS with the GP-UCB correction (``top_k = 1``).

Run it::

    phyplan-eval --agent mcts-tool-control --task all --contexts 20
"""
from __future__ import annotations

import dataclasses

import numpy as np

from phyplan_agents import TaskDescription
from phyplan_agents.phyplan.agent import PhyPlanAgent, PhyPlanConfig
from phyplan_agents.phyplan.planning.gflownet import UNDECIDED
from phyplan_agents.phyplan.planning.planner import Construction
from phyplan_envs.description import ConstructionSpace


@dataclasses.dataclass
class _OuterNode:
    """A partial construction in the outer tree: the mean score of the completions scored below it."""

    prefix: tuple[int, ...]
    visits: int = 0
    total: float = 0.0
    children: list[_OuterNode] | None = None

    @property
    def value(self) -> float:
        return self.total / self.visits if self.visits else 0.0


class MCTSToolControlAgent(PhyPlanAgent):
    """The MCTS Tool+Control selector: outer MCTS over the construction, inner MCTS over its controls.

    :param outer_iterations: expansions of the outer tree (the original: 2).
    :param exploration: the outer UCB's weight c.
    """

    def __init__(self, outer_iterations: int = 2, exploration: float = 0.7):
        super().__init__(PhyPlanConfig(top_k=1))
        self.outer_iterations = outer_iterations
        self.exploration = exploration

    def propose_constructions(self, task: TaskDescription) -> list[Construction]:
        space = task.constructions
        root = _OuterNode(())
        for _ in range(self.outer_iterations):
            path = [root]
            while path[-1].children:
                path.append(self._select(path[-1]))
            leaf = path[-1]
            if len(leaf.prefix) == space.n_positions:  # a complete construction: nothing left to expand
                break
            self._expand(leaf, space, path)
        return [max(self.construction_rewards, key=self.construction_rewards.get)]

    def _select(self, node: _OuterNode) -> _OuterNode:
        bonus = [self.exploration * np.sqrt(np.log(node.visits) / child.visits) for child in node.children]
        return node.children[int(np.argmax([child.value + b for child, b in zip(node.children, bonus)]))]

    def _expand(self, leaf: _OuterNode, space: ConstructionSpace, path: list[_OuterNode]) -> None:
        position = len(leaf.prefix)
        partial = np.full((1, space.n_positions), UNDECIDED, dtype=np.int64)
        partial[0, :position] = leaf.prefix
        options = np.flatnonzero(space.valid_options(partial, position)[0])
        leaf.children = [_OuterNode(leaf.prefix + (int(o),)) for o in options]
        completions = np.repeat(partial, len(options), axis=0)
        completions[:, position] = options
        for later in range(position + 1, space.n_positions):  # uniform over the valid options, in order
            valid = space.valid_options(completions, later)
            completions[:, later] = [self.rng.choice(np.flatnonzero(row)) for row in valid]
        scores = self.construction_reward(completions)  # one batched inner MCTS for every child
        for child, score in zip(leaf.children, scores):
            child.visits, child.total = 1, float(score)
        for node in path:
            node.visits += len(scores)
            node.total += float(scores.sum())
