"""The baselines as the ``phyplan.agents`` entry points name them (``setup.cfg``).

Light on purpose: listing the agents imports this module, not the agents (nor torch, nor an LLM
client). Each spec's ``entry_point`` is the class the harness builds in the agent's process.
"""
from phyplan_agents.eval.registry import DEFAULT_FIT_BUDGET, AgentSpec

RANDOM = AgentSpec("random", "baselines.random_agent:RandomAgent", paper_name="Random",
                   summary="uniform random controls on the task's reference construction")
RANDOM_TOOLS = AgentSpec("random-tools", "baselines.random_agent:RandomToolsAgent",
                         summary="a uniformly random valid construction and uniform random controls each trial")
LLM = AgentSpec("llm", "baselines.llm.agent:LLMAgent", paper_name="LLM", requires=("openai",), extra="llm",
                availability="baselines.llm.config:endpoint_availability",
                summary="an OpenAI-compatible chat model proposes the controls of the reference construction "
                        "from the task description and per-trial miss feedback")
LLM_TOOLS = AgentSpec("llm-tools", "baselines.llm.agent:LLMToolsAgent", requires=("openai",), extra="llm",
                      availability="baselines.llm.config:endpoint_availability",
                      summary="the LLM baseline that also chooses the construction (tools per slot, material choices)")
# The learning control selectors train on random real trials. Their configs default to the paper's
# 1000 real samples; the default budget (200) is the quick leaderboard's (its run time: the README's
# "The main job itself"); `--fit-budget 1000` (or a UnitSpec with fit_budget=1000) runs the paper's setting.
DQN = AgentSpec("dqn", "baselines.dqn_agent:DQNAgent", paper_name="DQN", fit_budget=DEFAULT_FIT_BUDGET,
                requires=("torch",), extra="agents",
                summary="PHYRE-style Q(goal, controls) network on random real trials; best of 1000 random controls "
                        "by Q + GP-UCB")
PPO = AgentSpec("ppo", "baselines.ppo_agent:PPOAgent", paper_name="PPO", fit_budget=DEFAULT_FIT_BUDGET,
                requires=("torch", "stable_baselines3"), extra="agents",
                summary="stable-baselines3 PPO on the reference construction; best of 1000 policy samples by GP-UCB")
PPO_NOADAPT = AgentSpec("ppo-noadapt", "baselines.ppo_agent:PPONoAdaptAgent", fit_budget=DEFAULT_FIT_BUDGET,
                        requires=("torch", "stable_baselines3"), extra="agents", ablation=True,
                        summary="PPO without its GP: the policy's mean, then one fresh policy sample per trial (the "
                                "same trained policy as ppo)")
MBPO = AgentSpec("mbpo", "baselines.mbpo_agent:MBPOAgent", paper_name="MBPO", fit_budget=DEFAULT_FIT_BUDGET,
                 requires=("torch",), extra="agents",
                 summary="PILCO-style policy trained through a GP outcome model of random real trials; GP adaptation "
                         "in each context")
MCTS_TOOL_CONTROL = AgentSpec("mcts-tool-control", "baselines.mcts_tool_control:MCTSToolControlAgent",
                              paper_name="MCTS Tool+Control", requires=("torch",), extra="agents",
                              summary="outer MCTS over the construction (2 iterations) instead of the GFlowNet, then "
                                      "PhyPlan's controls")
