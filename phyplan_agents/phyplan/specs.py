"""PhyPlan and its ablations as the ``phyplan.agents`` entry points name them (``setup.cfg``).

Light on purpose: listing the agents imports this module, not the planner (nor torch).
"""
from phyplan_agents.eval.registry import AgentSpec

_NEEDS = dict(requires=("torch", "gpytorch"), extra="agents")

PHYPLAN = AgentSpec("phyplan", "phyplan_agents.phyplan.agent:PhyPlanAgent", paper_name="PhyPlan", **_NEEDS,
                    summary="GFlowNet top-3 constructions, soft-adaptive MCTS controls on the PINN proxy, GP-UCB "
                            "reward correction")
PHYPLAN_NOADAPT = AgentSpec("phyplan-noadapt", "phyplan_agents.phyplan.agent:PhyPlanNoAdaptAgent", **_NEEDS,
                            summary="PhyPlan without the GP correction (paper Fig. 11 ablation)")
PHYPLAN_CONVMCTS = AgentSpec("phyplan-convmcts", "phyplan_agents.phyplan.agent:PhyPlanConvMCTSAgent", **_NEEDS,
                             summary="PhyPlan with mean-backup (conventional) MCTS (paper Fig. 12 ablation)")
