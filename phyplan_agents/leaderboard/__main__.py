"""``python -m phyplan_agents.leaderboard``: the same as ``phyplan-leaderboard``."""
import sys

from phyplan_agents.leaderboard.cli import main

if __name__ == "__main__":
    sys.exit(main())
