"""``python -m phyplan_agents``: the registered agents, the command lines and the docs."""
from __future__ import annotations

import phyplan_agents

NEXT_STEPS = """\
Run:
  phyplan-leaderboard                                  every available agent on every task (quick default)
  phyplan-eval --agent random --task Launch --contexts 20
  phyplan-eval --help, phyplan-leaderboard --help      every option

Read: docs/leaderboard.md (protocol, results, adding an agent), docs/algorithms.md (what each agent is),
      docs/phyplan.md, docs/baselines.md, docs/llm.md; the tasks: python -m phyplan_envs"""


def main() -> None:
    """Print the registered agents, whether each can run here, and how to run them."""
    print(f"phyplan_agents {phyplan_agents.__version__}: the agent protocol, the harness, the leaderboard, PhyPlan\n")
    print("Registered agents:")
    for spec in phyplan_agents.registered_agents():
        available, reason = spec.check_available()
        print(f"  {spec.name:<18} {spec.summary}" + ("" if available else f"  [not available: {reason}]"))
    print()
    print(NEXT_STEPS)


if __name__ == "__main__":
    main()
