"""Accuracy of the batched proxy simulator against MuJoCo on random and on good actions, per task.

    python benchmarks/proxy_accuracy.py                 # every task, the accuracy table of docs/proxy.md
    python benchmarks/proxy_accuracy.py --tasks Launch --random 100 --good 30

For each task, actions are drawn from a sensible construction (Launch: any pendulum; Slide: any
pendulum and table friction; Bounce: any wedge; Bridge: pendulum + bridge, half of them with the
bridge on the strike's path; Ricochet: pendulum + wedge, half of them with the wedge on the ball's
path) with uniform controls, and run both in MuJoCo and in the proxy:

* random actions: each with a goal from the task's distribution;
* good actions: random actions whose real reward is >= 0.5 for a goal from the task's
  distribution. The goal is chosen from the real outcome, never from the proxy (box goals: the
  action is run once without the box in reach, a goal near its landing point is drawn, and the
  action is run again with that goal, so the box's walls act as in any trial).

Reported: median and 90th-percentile landing error |p_proxy - p_real| and the Pearson correlation
of proxy and real rewards. The proxy's speed against MuJoCo, at the batch sizes PhyPlan uses, and
its error on the actions PhyPlan plans are ``benchmarks/proxy_speed.py``'s.
"""
from __future__ import annotations

import argparse
import json
import math
from dataclasses import asdict, dataclass

import gymnasium as gym
import numpy as np
import torch

import phyplan_envs
from phyplan_agents.phyplan.proxy import make_proxy
from phyplan_envs.catalog import ToolKind, options_of_kind
from phyplan_envs.description import reward

PENDULUMS = options_of_kind(ToolKind.PENDULUM)
WEDGES = options_of_kind(ToolKind.WEDGE)
BRIDGES = options_of_kind(ToolKind.BRIDGE)
FAR_GOAL = (5.0, 5.0)  # out of every scene: its box cannot interfere
GOOD_REWARD = 0.5
GOAL_DRAWS = 400


def sample_actions(description, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``n`` actions of the task's sensible constructions with uniform controls."""
    layout = description.layout
    controls = rng.uniform(layout.low, layout.high, (n, len(layout.low)))
    half = np.arange(n) < n // 2
    task = description.name
    if task == "Bounce":
        tools = rng.choice(WEDGES, (n, 1))
    elif task in ("Launch", "Slide"):
        tools = rng.choice(PENDULUMS, (n, 1))
        if task == "Slide":
            tools = np.hstack([tools, rng.integers(0, len(description.material_choices[0].frictions), (n, 1))])
    else:
        second = BRIDGES if task == "Bridge" else WEDGES
        tools = np.stack([rng.choice(PENDULUMS, n), rng.choice(second, n)], axis=1)
        # The strike goes along polar angle psi - pi/2 (mod 2 pi): put slot 2 on that path for half.
        path_angle = controls[:, layout.index("slot1_pendulum_plane")] - math.pi / 2 + 2 * math.pi
        if task == "Bridge":
            aligned = path_angle - math.pi  # slot 2 sits at polar angle slot2_angle + pi
            controls[half, layout.index("slot2_angle")] = aligned[half]
            controls[half, layout.index("slot2_bridge_yaw")] = aligned[half]
        else:
            controls[half, layout.index("slot2_angle")] = path_angle[half]
    return tools.astype(int), controls


def run_real(env, tools: np.ndarray, controls: np.ndarray, goal) -> np.ndarray:
    env.reset(options={"goal": np.asarray(goal, dtype=float)})
    _, _, _, _, info = env.step({"tools": tools, "controls": controls})
    return info["outcome"]


@dataclass
class TaskReport:
    task: str
    random_actions: int
    random_median_error_m: float
    random_p90_error_m: float
    random_reward_pearson: float
    good_actions: int
    good_median_error_m: float
    good_p90_error_m: float
    good_reward_pearson: float


def evaluate(task: str, n_random: int, n_good: int, max_good_tries: int, seed: int) -> TaskReport:
    rng = np.random.default_rng(seed)
    env = gym.make(phyplan_envs.ENV_ID_OF[task], max_trials=10 ** 9)
    env.reset(seed=seed)
    description = env.unwrapped.description
    sampler = env.unwrapped.task.sample_goal
    start = np.asarray(description.object.start[:2])
    box_goal = description.goal.kind == "box"
    proxy = make_proxy(description)

    # Random actions, each with its own goal.
    tools, controls = sample_actions(description, n_random, rng)
    goals = np.array([sampler(rng) for _ in range(n_random)])
    real = np.array([run_real(env, t, c, g) for t, c, g in zip(tools, controls, goals)])
    predicted = proxy.outcomes(tools, controls, goals)
    random_errors = np.linalg.norm(predicted - real, axis=1)
    random_pearson = np.corrcoef(reward(predicted, goals, start), reward(real, goals, start))[0, 1]

    # Good actions: real reward >= 0.5 for a goal drawn from the task's distribution.
    good_tools, good_controls, good_goals, good_real = [], [], [], []
    tries = 0
    while len(good_tools) < n_good and tries < max_good_tries:
        batch_tools, batch_controls = sample_actions(description, 50, rng)
        for t, c in zip(batch_tools, batch_controls):
            tries += 1
            free = run_real(env, t, c, FAR_GOAL)
            candidates = np.array([sampler(rng) for _ in range(GOAL_DRAWS)])
            near = candidates[reward(free, candidates, start) >= GOOD_REWARD]
            if len(near) == 0:
                continue
            goal = near[rng.integers(len(near))]
            outcome = run_real(env, t, c, goal) if box_goal else free
            if reward(outcome, goal, start) >= GOOD_REWARD:
                good_tools.append(t), good_controls.append(c), good_goals.append(goal), good_real.append(outcome)
            if len(good_tools) >= n_good:
                break
    good_tools, good_controls = np.array(good_tools), np.array(good_controls)
    good_goals, good_real = np.array(good_goals), np.array(good_real)
    if len(good_tools):
        good_predicted = proxy.outcomes(good_tools, good_controls, good_goals)
        good_errors = np.linalg.norm(good_predicted - good_real, axis=1)
        good_pearson = float(np.corrcoef(reward(good_predicted, good_goals, start),
                                         reward(good_real, good_goals, start))[0, 1])
    else:
        good_errors, good_pearson = np.array([math.nan]), math.nan

    env.close()
    return TaskReport(task, n_random, float(np.median(random_errors)), float(np.percentile(random_errors, 90)),
                      float(random_pearson), len(good_tools), float(np.median(good_errors)),
                      float(np.percentile(good_errors, 90)), good_pearson)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(phyplan_envs.TASK_NAMES))
    parser.add_argument("--random", type=int, default=200, help="random actions per task")
    parser.add_argument("--good", type=int, default=60, help="good actions (real R >= 0.5) per task")
    parser.add_argument("--max-good-tries", type=int, default=3000, help="actions tried to find the good ones")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", help="also write the reports to this file")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    reports = []
    print(f"{'task':9} {'rand err':>9} {'rand p90':>9} {'rand r':>7} {'good n':>6} {'good err':>9} {'good p90':>9} "
          f"{'good r':>7}")
    for task in args.tasks:
        report = evaluate(task, args.random, args.good, args.max_good_tries, args.seed)
        reports.append(report)
        print(f"{task:9} {report.random_median_error_m * 100:7.1f}cm {report.random_p90_error_m * 100:7.1f}cm "
              f"{report.random_reward_pearson:7.3f} {report.good_actions:6d} {report.good_median_error_m * 100:7.1f}cm "
              f"{report.good_p90_error_m * 100:7.1f}cm {report.good_reward_pearson:7.3f}", flush=True)
    if args.json:
        with open(args.json, "w") as handle:
            json.dump([asdict(r) for r in reports], handle, indent=1)


if __name__ == "__main__":
    main()
