"""Animated GIFs of a trial that lands in the goal, one per task (the README's and docs/tasks.md's pictures).

    python examples/readme_gifs.py                       # every task but the held-out -> docs/img/<task>.gif
    python examples/readme_gifs.py --tasks Bounce --contexts 3
    python examples/readme_gifs.py --tasks Cascade            # a held-out task: the oracle's trial
    python examples/readme_gifs.py --tasks Causeway --oracle-pool 2048

For each task, PhyPlan plays test contexts (5 real trials each, in this process) until one of its
trials lands in the goal square; that trial is replayed on a fresh env with ``record_trials=True``
and its frames are written as a GIF. No agent may run on a held-out task (``Task.held_out``) before
the frozen rerun, so for those the trial is the oracle's (``phyplan_envs.analysis.oracle``, a search
on the simulator over the reference construction's controls) on goals the task's own sampler draws,
not an agent's on a context. It needs the ``agents`` and ``video`` extras and a rendering backend
(on a headless Linux machine: ``MUJOCO_GL=egl``).
"""
from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np

import phyplan_envs
from phyplan_agents.eval.contexts import agent_seed, context_goal
from phyplan_envs.analysis.oracle import ControlSearch

OUT_DIR = Path(__file__).resolve().parents[1] / "docs" / "img"
ORACLE_TARGET = 0.97  # the oracle's search stops at this reward: well inside the goal square at the tasks' distances


def landing_trial(task: str, contexts: int, trials: int, seed: int) -> tuple[np.ndarray, dict] | None:
    """The goal and action of PhyPlan's first trial that lands in the goal square, or None."""
    from phyplan_agents.phyplan.agent import PhyPlanAgent

    env = gym.make(phyplan_envs.ENV_ID_OF[task], max_trials=trials)
    try:
        for index in range(contexts):
            goal = context_goal(task, "test", index)
            agent = PhyPlanAgent()
            obs, _ = env.reset(options={"goal": goal})
            agent.reset(env.unwrapped.description, obs, agent_seed(seed, task, "test", index))
            for trial in range(1, trials + 1):
                action = agent.act(obs)
                obs, reward, terminated, truncated, info = env.step(action)
                print(f"{task} context {index} trial {trial}: R = {reward:.3f}, event {info['event']}")
                if info["success"]:
                    return goal, action
                agent.observe({"tools": np.asarray(action["tools"]), "controls": np.asarray(action["controls"])},
                              float(reward), info["outcome"].copy(), obs)
                if terminated or truncated:
                    break
    finally:
        env.close()
    return None


def oracle_landing_trial(task: str, goals: int, seed: int, pool: int = 256) -> tuple[np.ndarray, dict] | None:
    """The goal and action of the oracle's first trial that lands in the goal square, or None.

    The goals are the task's own (``sample_goal`` seeded with ``seed``), not an agent split's contexts;
    the construction is the task's reference one."""
    env = gym.make(phyplan_envs.ENV_ID_OF[task]).unwrapped
    try:
        construction = tuple(env.description.reference_construction)
        search = ControlSearch(env, construction, pool_size=pool, seed=seed)
        rng = np.random.default_rng(seed)
        for index in range(goals):
            goal = env.task.sample_goal(rng)
            value, controls = search.best_for_goal(goal, budget=240, target=ORACLE_TARGET)
            env.reset(options={"goal": goal})
            info = env.step({"tools": np.array(construction), "controls": controls})[4]
            print(f"{task} oracle goal {index} {np.round(goal, 3).tolist()}: R = {value:.3f}, event {info['event']}")
            if info["success"]:
                return goal, {"tools": np.array(construction), "controls": controls}
    finally:
        env.close()
    return None


def record_gif(task: str, goal: np.ndarray, action: dict, path: Path, width: int, height: int) -> int:
    """Replay ``action`` in the context of ``goal`` and write its frames to ``path``; returns the frame count."""
    import imageio.v2 as imageio  # optional dependency: the ``video`` extra

    env = gym.make(phyplan_envs.ENV_ID_OF[task], render_mode="rgb_array", record_trials=True, width=width, height=height)
    fps = env.metadata["render_fps"]
    try:
        env.reset(options={"goal": goal})
        _, _, _, _, info = env.step(action)
    finally:
        env.close()
    if not info["success"]:
        raise RuntimeError(f"{task}: the replayed trial did not land in the goal (event {info['event']})")
    # A trial lasts about a second: play it at half speed, then hold the landing for a second.
    frames = info["frames"]
    durations = [2000 / fps] * len(frames)
    durations[-1] += 1000
    imageio.mimsave(path, frames, duration=durations, loop=0)
    return len(frames)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tasks", nargs="+", default=list(phyplan_envs.TASK_NAMES), choices=list(phyplan_envs.TASKS),
                        help="default: every task but the held-out ones, which are asked for by name")
    parser.add_argument("--contexts", type=int, default=5,
                        help="test contexts (held-out tasks: oracle goals) tried per task before giving up")
    parser.add_argument("--trials", type=int, default=5, help="real trials per context")
    parser.add_argument("--seed", type=int, default=0, help="evaluation seed (the agent's seeds derive from it)")
    parser.add_argument("--oracle-pool", type=int, default=256,
                        help="held-out tasks: random control vectors the oracle simulates before its goals' searches "
                             "(Causeway needs 2048 to put both bridges on the path)")
    parser.add_argument("--width", type=int, default=480)
    parser.add_argument("--height", type=int, default=360)
    parser.add_argument("--out-dir", type=Path, default=OUT_DIR)
    args = parser.parse_args(argv)
    from phyplan_agents.runtime import setup_runtime

    setup_runtime()
    args.out_dir.mkdir(parents=True, exist_ok=True)
    missing = []
    for task in args.tasks:
        if phyplan_envs.TASKS[task].held_out:
            found = oracle_landing_trial(task, args.contexts, args.seed, args.oracle_pool)
        else:
            found = landing_trial(task, args.contexts, args.trials, args.seed)
        if found is None:
            missing.append(task)
            print(f"{task}: no trial landed in the goal in {args.contexts} contexts")
            continue
        path = args.out_dir / f"{task.lower()}.gif"
        frames = record_gif(task, *found, path, args.width, args.height)
        print(f"{path}: {frames} frames, {path.stat().st_size / 1e3:.0f} kB")
    return 1 if missing else 0


if __name__ == "__main__":
    raise SystemExit(main())
