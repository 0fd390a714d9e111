"""Per-goal solvability certificate of one construction (the slow test's search, with its figures).

    python benchmarks/solvability_study.py --task Ricochet [--construction 9 6] [--goals 20]
        [--pool 1024] [--budget 480] [--passes 1]

Runs :class:`~phyplan_envs.analysis.oracle.ControlSearch` on the goals ``tests/envs/test_solvability.py`` samples
(seed 2024) and prints the best reward found for each goal, how many reach R >= 0.9, the real
trials spent and the time; first, what the pool alone covers (the R of its outcome nearest to each
goal). ``--passes`` > 1 searches the goals still below 0.9 again, from the
candidates every earlier search simulated (the archive grows with each goal).
"""
import argparse
import time

import numpy as np

import phyplan_envs
from phyplan_envs.analysis.oracle import ControlSearch, nearest_reward

SOLVED = 0.9
GOAL_SEED = 2024  # the slow test's goals


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", required=True, choices=list(phyplan_envs.TASKS))  # held-out ones too: no agent
    parser.add_argument("--construction", type=int, nargs="+", help="default: the task's reference construction")
    parser.add_argument("--goals", type=int, default=20)
    parser.add_argument("--pool", type=int, default=1024)
    parser.add_argument("--budget", type=int, default=480, help="candidates per goal and pass")
    parser.add_argument("--passes", type=int, default=1, help="0: only report what the pool covers")
    parser.add_argument("--seed", type=int, default=0, help="seed of the search (not of the goals)")
    args = parser.parse_args()
    task = phyplan_envs.TASKS[args.task]()
    construction = tuple(args.construction or task.reference_construction)
    rng = np.random.default_rng(GOAL_SEED)
    goals = [task.sample_goal(rng) for _ in range(args.goals)]
    started = time.time()
    search = ControlSearch(phyplan_envs.PhyPlanEnv(task), construction, pool_size=args.pool, seed=args.seed)
    # Before any goal's search: the R of the pool outcome nearest to each goal (what the pool covers).
    covered = [nearest_reward(search.simulated_outcomes, goal, task.object.start) for goal in goals]
    print(f"{args.task} {construction} pool of {args.pool}: R of the nearest pool outcome per goal:",
          " ".join(f"{c:.2f}" for c in covered), flush=True)
    best = np.full(len(goals), -np.inf)
    for number in range(1, args.passes + 1):
        for i, goal in enumerate(goals):
            if best[i] < SOLVED:
                best[i] = max(best[i], search.best_for_goal(goal, budget=args.budget, target=SOLVED)[0])
        print(f"{args.task} {construction} pass {number}: {int((best >= SOLVED).sum())} of {len(goals)} goals at "
              f"R >= {SOLVED}; {search.trials} real trials, {time.time() - started:.0f} s", flush=True)
        print("  best R per goal:", " ".join(f"{b:.3f}" for b in best), flush=True)


if __name__ == "__main__":
    main()
