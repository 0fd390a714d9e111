"""Trial wall time per task on one core, and raw MuJoCo steps per second.

    python benchmarks/trial_speed.py [--trials 100] [--seed 0]

Trials use the reference construction with uniform random controls (the Random baseline's
distribution), each on a fresh context. Targets (issue 2): median trial under 40 ms for Launch,
Bounce and Ricochet, under 100 ms for Slide and Bridge. 'cpu ms' is the median CPU time of this
process per trial (``time.process_time``): on a shared machine it moves less with the load than the
wall time does, so compare two versions by it, run side by side.
"""
import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

import phyplan_envs  # noqa: E402
from phyplan_envs.wrappers import ReferenceTools  # noqa: E402

TARGET_MS = {"Launch": 40, "Bounce": 40, "Ricochet": 40, "Slide": 100, "Bridge": 100}


def raw_steps_per_second(env, steps: int = 20000) -> float:
    simulator = env.unwrapped._simulator
    model, data = simulator.model, simulator.data
    mujoco.mj_resetData(model, data)
    start = time.perf_counter()
    mujoco.mj_step(model, data, steps)
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--trials", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    print(f"{'task':9s} {'median ms':>9s} {'p90 ms':>7s} {'cpu ms':>6s} {'trials/s':>8s} {'sim s/trial':>11s} "
          f"{'MuJoCo steps/s':>14s} {'target ms':>9s}  ok")
    for name in phyplan_envs.TASK_NAMES:
        env = ReferenceTools(gym.make(phyplan_envs.ENV_ID_OF[name], max_trials=args.trials))
        env.reset(seed=args.seed)
        times, cpu_times, sim_times = [], [], []
        for _ in range(args.trials):
            controls = rng.uniform(env.action_space.low, env.action_space.high)
            start, cpu_start = time.perf_counter(), time.process_time()
            _, _, terminated, _, info = env.step(controls)
            times.append(time.perf_counter() - start)
            cpu_times.append(time.process_time() - cpu_start)
            sim_times.append(info["sim_time"])
            if terminated:
                env.reset()
        ms = 1000 * np.array(times)
        median = float(np.median(ms))
        print(f"{name:9s} {median:9.1f} {np.percentile(ms, 90):7.1f} {1000 * np.median(cpu_times):6.1f} "
              f"{1000 / ms.mean():8.1f} "
              f"{np.mean(sim_times):11.2f} {raw_steps_per_second(env):14.0f} {TARGET_MS[name]:9d}  "
              f"{'yes' if median < TARGET_MS[name] else 'NO'}")


if __name__ == "__main__":
    main()
