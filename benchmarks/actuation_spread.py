"""How far one repeated action's landing points spread in the realistic setting, per task.

    python benchmarks/actuation_spread.py [--contexts 8] [--trials 8] [--seed 0]

Per task: one action of the reference construction, chosen as a careful agent would: of the
candidates of the oracle's random pool (``--seed``) that land inside the task's goal region (within
5 cm of one of 500 goals drawn from its distribution; the 8 nearest), the one whose landings spread
least over 4 noisy trials in a context not measured below (a shot that grazes a rail or an edge
is a poor choice under noise). The goal is then put where that action lands in the ideal setting,
so that the ideal shot is a hit. The action is then
repeated ``--trials`` times in each of ``--contexts`` contexts (``reset(seed=c)``), with actuation
noise only, with unknown physics only and with both (``docs/realistic.md`` has the magnitudes).
Columns (cm): *within* is the RMS distance of a context's landings from their own mean, pooled over
contexts (the per-trial error); *across* is the RMS distance of the contexts' mean landings from
their grand mean (what the context's calibration offset and true physics add); *in goal* is the
share of all trials that still land in the goal square and *other end* the share whose trial ended
another way than the ideal shot (at rest instead of landing, or the reverse: a puck that ran off
its table or the bridge's deck; landing on the floor or on a goal box's wall count alike).
"""
import argparse
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from phyplan_envs.analysis.oracle import ControlSearch  # noqa: E402
from phyplan_envs.env import PhyPlanEnv  # noqa: E402
from phyplan_envs.tasks import TASKS  # noqa: E402

SCREEN_CONTEXT = 10_000  # the context the candidate shots are screened in (the measured ones are 0, 1, ...)
SCREEN_TRIALS = 4
LANDED = ("floor", "goal")  # an airborne object's first touch down, wherever it is

PARTS = {"actuation": {"actuation_noise": 1.0, "physics_variation": 0.0},
         "physics": {"actuation_noise": 0.0, "physics_variation": 1.0},
         "both": {"actuation_noise": 1.0, "physics_variation": 1.0}}


def hitting_action(task: str, seed: int) -> tuple[dict, np.ndarray, str]:
    """An action of the reference construction, the goal it hits in the ideal setting and how that
    trial ends."""
    env = PhyPlanEnv(task)
    rng = np.random.default_rng(seed)
    goals = np.array([env.task.sample_goal(rng) for _ in range(500)])
    construction = env.description.reference_construction
    search = ControlSearch(env, construction, pool_size=256, seed=seed)
    pool_outcomes = search.simulated_outcomes[:len(search.pool)]
    gaps = np.linalg.norm(pool_outcomes[:, None] - goals[None], axis=-1).min(axis=1)
    inside = [i for i in np.argsort(gaps)[:8] if gaps[i] <= 0.05] or [int(np.argmin(gaps))]
    actions = [{"tools": np.array(construction),
                "controls": search.controls(search.pool[i], search.pool_anchored[i])} for i in inside]
    spread = [spreads(landings(task, candidate, goals[0], PARTS["actuation"], SCREEN_TRIALS,
                               first_context=SCREEN_CONTEXT)[0])[0] for candidate in actions]
    action = actions[int(np.argmin(spread))]
    env.reset(options={"goal": goals[0]})
    info = env.step(action)[4]
    return action, info["outcome"], end(info["event"])


def end(event) -> str:
    """How a trial ended: ``"landed"``, ``"rest"``, ``"time_cap"`` or ``"unstable"``."""
    return "landed" if str(event) in LANDED else str(event)


def landings(task: str, action: dict, goal: np.ndarray, parts: dict, trials: int, contexts: int = 1,
             first_context: int = 0):
    """Landing points (contexts, trials, 2), success flags and terminal events of ``action`` repeated
    per context."""
    env = PhyPlanEnv(task, setting="realistic", perception="exact", max_trials=trials,
                     terminate_on_success=False, **parts)
    points, hits = np.zeros((contexts, trials, 2)), np.zeros((contexts, trials), dtype=bool)
    events = np.empty((contexts, trials), dtype=object)
    for context in range(contexts):
        env.reset(seed=first_context + context, options={"goal": goal})
        for trial in range(trials):
            info = env.step(action)[4]
            points[context, trial], hits[context, trial] = info["outcome"], info["success"]
            events[context, trial] = end(info["event"])
    return points, hits, events


def spreads(points: np.ndarray) -> tuple[float, float]:
    """(within-context, across-context) RMS distances in cm."""
    means = points.mean(axis=1)
    within = np.sqrt(np.mean(np.sum((points - means[:, None]) ** 2, axis=-1)))
    across = np.sqrt(np.mean(np.sum((means - means.mean(axis=0)) ** 2, axis=-1)))
    return 100 * within, 100 * across


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--contexts", type=int, default=8)
    parser.add_argument("--trials", type=int, default=8)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    header = "| task | goal (the ideal landing), its end | " + " | ".join(f"{part}: within / across cm, in goal, other end" for part in PARTS) + " |"
    print(header)
    print("|---" * (2 + len(PARTS)) + "|")
    for task in TASKS:
        action, goal, event = hitting_action(task, args.seed)
        cells = []
        for parts in PARTS.values():
            points, hits, events = landings(task, action, goal, parts, args.trials, args.contexts)
            within, across = spreads(points)
            cells.append(f"{within:.1f} / {across:.1f}, {hits.mean():.0%}, {np.mean(events != event):.0%}")
        print(f"| {task} | ({goal[0]:.2f}, {goal[1]:.2f}), {event} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
