"""PhyPlan and its ablations as the ``phyplan.agents`` entry points name them (``setup.cfg``).

Light on purpose: listing the agents imports this module, not the planner (nor torch).
"""
from phyplan_agents.eval.registry import AgentSpec

_NEEDS = dict(requires=("torch",), extra="agents")
#: Rows of the ablation and robustness studies: the paper preset runs them, the quick one (the README's
#: main job) only when named (``--agents phyplan-latentadapt-robust``), to keep its run time.
_ABLATION = dict(_NEEDS, ablation=True)

PHYPLAN = AgentSpec("phyplan", "phyplan_agents.phyplan.agent:PhyPlanAgent", paper_name="PhyPlan", **_NEEDS,
                    summary="GFlowNet top-3 constructions, soft-adaptive MCTS controls on the PINN proxy, GP-UCB "
                            "reward correction")
PHYPLAN_NOADAPT = AgentSpec("phyplan-noadapt", "phyplan_agents.phyplan.agent:PhyPlanNoAdaptAgent", **_NEEDS,
                            summary="PhyPlan without the GP correction (paper Fig. 11 ablation)")
PHYPLAN_CONVMCTS = AgentSpec("phyplan-convmcts", "phyplan_agents.phyplan.agent:PhyPlanConvMCTSAgent", **_NEEDS,
                             summary="PhyPlan with mean-backup (conventional) MCTS (paper Fig. 12 ablation)")
PHYPLAN_PAPER_MCTS = AgentSpec("phyplan-paper-mcts", "phyplan_agents.phyplan.agent:PhyPlanPaperMCTSAgent", **_ABLATION,
                               summary="PhyPlan with Algorithm 1 as written (D = 20, K = 25, c = 0.7, one completion "
                                       "per pick, UCB decision) in every search, none of our additions")
PHYPLAN_AUTHORS = AgentSpec("phyplan-authors", "phyplan_agents.phyplan.agent:PhyPlanAuthorsAgent", **_ABLATION,
                            summary="PhyPlan with the authors' released search (one depth-H tree, c = 1, early stop) "
                                    "in every search")
PHYPLAN_NO_KEEPBEST = AgentSpec("phyplan-no-keepbest", "phyplan_agents.phyplan.agent:PhyPlanNoKeepBestAgent",
                                **_ABLATION,
                                summary="PhyPlan whose searches return their decision, not their best evaluation")
PHYPLAN_NO_REFINE = AgentSpec("phyplan-no-refine", "phyplan_agents.phyplan.agent:PhyPlanNoRefineAgent", **_ABLATION,
                              summary="PhyPlan without the finer search around its plans at reset")
PHYPLAN_NO_LOCAL_REPLAN = AgentSpec("phyplan-no-local-replan", "phyplan_agents.phyplan.agent:PhyPlanNoLocalReplanAgent",
                                    **_ABLATION,
                                    summary="PhyPlan replanning over each control's whole range after a trial")
PHYPLAN_ONE_COMPLETION = AgentSpec("phyplan-one-completion", "phyplan_agents.phyplan.agent:PhyPlanOneCompletionAgent",
                                   **_ABLATION, summary="PhyPlan with one random completion per UCB pick instead of 4")
PHYPLAN_UCB_DECISION = AgentSpec("phyplan-ucb-decision", "phyplan_agents.phyplan.agent:PhyPlanUCBDecisionAgent",
                                 **_ABLATION, summary="PhyPlan fixing each control by UCB (Algorithm 1's line 19) instead "
                                                   "of by value")
PHYPLAN_MODELADAPT = AgentSpec("phyplan-modeladapt", "phyplan_agents.phyplan.model_adaptation:PhyPlanModelAdaptAgent",
                               **_NEEDS, summary="PhyPlan whose proxy outcomes are corrected by a GP of the landing "
                                                 "offsets of the context's trials, instead of its reward GP")
PHYPLAN_LATENTADAPT = AgentSpec("phyplan-latentadapt",
                                "phyplan_agents.phyplan.latent_adaptation:PhyPlanLatentAdaptAgent", **_NEEDS,
                                summary="PhyPlan-ModelAdapt planning on the proxy of the context's latent physics "
                                        "(a friction scale and a restitution shift), MAP-inferred after each trial")
PHYPLAN_ROBUST = AgentSpec("phyplan-robust", "phyplan_agents.phyplan.agent:PhyPlanRobustAgent", **_ABLATION,
                           summary="PhyPlan whose plans score the expected proxy reward under the declared "
                                   "execution error (K = 8 common perturbations per context)")
PHYPLAN_NOADAPT_ROBUST = AgentSpec("phyplan-noadapt-robust", "phyplan_agents.phyplan.agent:PhyPlanNoAdaptRobustAgent",
                                   **_ABLATION, summary="PhyPlan-NoAdapt whose plans score the expected proxy reward "
                                                     "under the declared execution error")
PHYPLAN_ROBUSTGP = AgentSpec("phyplan-robustgp", "phyplan_agents.phyplan.agent:PhyPlanRobustGPAgent", **_ABLATION,
                             summary="PhyPlan with the repaired reward GP: each trial's noise is the reward scatter "
                                     "the proxy predicts under the declared execution error")
PHYPLAN_ROBUST_ROBUSTGP = AgentSpec("phyplan-robust-robustgp", "phyplan_agents.phyplan.agent:PhyPlanRobustFullAgent",
                                    **_ABLATION, summary="PhyPlan with robust plans and the repaired reward GP")
PHYPLAN_LATENTADAPT_ROBUST = AgentSpec("phyplan-latentadapt-robust",
                                       "phyplan_agents.phyplan.latent_adaptation:PhyPlanLatentAdaptRobustAgent",
                                       **_ABLATION, summary="PhyPlan-LatentAdapt whose plans score the expected proxy "
                                                         "reward under the declared execution error")
PHYPLAN_MATERIALADAPT_ROBUST = AgentSpec(
    "phyplan-materialadapt-robust", "phyplan_agents.phyplan.latent_adaptation:PhyPlanMaterialAdaptRobustAgent",
    **_ABLATION, summary="PhyPlan-LatentAdapt with robust plans and one latent friction scale and restitution shift "
                         "per material the context's trials touched")
