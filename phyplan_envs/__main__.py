"""``python -m phyplan_envs``: the tasks this package registers and where to go next."""
from __future__ import annotations

import phyplan_envs

NEXT_STEPS = """\
Use a task:
  import gymnasium as gym
  env = gym.make("phyplan_envs:phyplan/Launch-v0")   # or `import phyplan_envs` and "phyplan/Launch-v0"
  obs, info = env.reset(seed=0)                       # one episode = one context (a goal)
  obs, reward, terminated, truncated, info = env.step(env.action_space.sample())  # one trial

A task's documentation page:  python -c "import phyplan_envs; help(phyplan_envs.tasks.Launch)"
The contract and the deviations from the paper:  docs/tasks.md
Agents, the harness and the leaderboard:  python -m phyplan_agents"""


def main() -> None:
    """Print the registered tasks and how to use them."""
    print(f"phyplan_envs {phyplan_envs.__version__}: the PhyPlan tool-use tasks as MuJoCo Gymnasium environments\n")
    for cls in phyplan_envs.TASKS.values():
        task = cls()
        print(f"  {task.env_id:<22} {task.summary}")
    print()
    print(NEXT_STEPS)


if __name__ == "__main__":
    main()
