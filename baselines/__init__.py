"""Baseline agents, one short file each; ``baselines.specs`` names them to the ``phyplan.agents`` entry points."""
