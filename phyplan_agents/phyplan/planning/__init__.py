"""PhyPlan's planners (paper section 6): the GP reward correction, soft-adaptive MCTS over a
construction's controls, and the GFlowNet over constructions.

* :mod:`~phyplan_agents.phyplan.planning.gp`: :class:`RewardCorrection`, a residual GP per (context,
  construction) and the GP-UCB term ``mu + beta^(1/2) sigma``;
* :mod:`~phyplan_agents.phyplan.planning.mcts`: :func:`search_controls` (Algorithm 1, batched over several
  searches) with the presets of :class:`MCTSConfig`;
* :mod:`~phyplan_agents.phyplan.planning.gflownet`: :class:`ConstructionGFlowNet` over a task's
  ``ConstructionSpace`` and :func:`train_gflownet` (trajectory balance or flow matching).

The agents built from them are in :mod:`phyplan_agents.phyplan.agent`; see ``docs/phyplan.md``.
"""
from __future__ import annotations

# The first torch optimiser of a process imports torch._dynamo (5-8 s here): import it with this
# package, so that an agent pays it when it is built, not inside its first context's reasoning time.
import torch._dynamo  # noqa: F401

from phyplan_agents.phyplan.planning.gflownet import ConstructionGFlowNet, GFlowNetConfig, train_gflownet
from phyplan_agents.phyplan.planning.gp import RewardCorrection, ResidualGP
from phyplan_agents.phyplan.planning.mcts import MCTSConfig, SearchResult, search_controls

__all__ = ["ConstructionGFlowNet", "GFlowNetConfig", "MCTSConfig", "RewardCorrection",
           "ResidualGP", "SearchResult", "search_controls", "train_gflownet"]
