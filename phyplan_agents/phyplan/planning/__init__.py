"""PhyPlan's planners (paper section 6): soft-adaptive MCTS over a construction's controls and the
GFlowNet over constructions. The GP reward correction they search with,
:class:`~phyplan_agents.common.gp_ucb.RewardCorrection` (a residual GP per (context, construction) and
the GP-UCB term ``mu + beta^(1/2) sigma``), is shared with the baselines in :mod:`phyplan_agents.common`.

* :mod:`~phyplan_agents.phyplan.planning.mcts`: :func:`search_controls` (Algorithm 1, batched over several
  searches) with the presets of :class:`MCTSConfig`;
* :mod:`~phyplan_agents.phyplan.planning.gflownet`: :class:`ConstructionGFlowNet` over a task's
  ``ConstructionSpace`` and :func:`train_gflownet` (trajectory balance or flow matching).

The agents built from them are in :mod:`phyplan_agents.phyplan.agent`; see ``docs/phyplan.md``.
"""
from __future__ import annotations

from phyplan_agents.phyplan.planning.gflownet import ConstructionGFlowNet, GFlowNetConfig, train_gflownet
from phyplan_agents.phyplan.planning.mcts import MCTSConfig, SearchResult, search_controls

__all__ = ["ConstructionGFlowNet", "GFlowNetConfig", "MCTSConfig", "SearchResult", "search_controls",
           "train_gflownet"]
