"""Baseline agents, one short file each; each is registered by name in ``phyplan_agents.eval.registry``."""
