"""Baseline agents, one short file each (the LLM baseline, the package ``baselines.llm``, one file per part);
each is registered by name in ``phyplan_agents.eval.registry``."""
