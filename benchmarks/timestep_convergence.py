"""Timestep convergence: how far does halving the timestep move each task's outcomes?

    python benchmarks/timestep_convergence.py [--actions 40] [--seed 0] [--timestep 0.00025]

For each task, ``--actions`` random reference-construction trials run at the chosen timestep
(``phyplan_envs.contacts.TIMESTEP``) and at half of it, contacts unchanged. The contract
(docs/tasks.md section 1.7) asks that halving moves no outcome by more than 1 cm; the light 0.05 kg bob (several chaotic re-strikes)
is reported apart because its outcome is sensitive to any perturbation.
"""
import argparse

import numpy as np

import phyplan_envs
from phyplan_envs.analysis.oracle import FAR_GOAL


def outcomes(name: str, actions: list[dict], timestep: float) -> np.ndarray:
    env = phyplan_envs.PhyPlanEnv(name)
    env._scene.model.opt.timestep = timestep
    env._simulator = type(env._simulator)(env._scene, env.description.layout)  # re-derive the chunk length
    result = []
    for action in actions:
        env.reset(options={"goal": FAR_GOAL})
        result.append(env.step(action)[4]["outcome"])
    return np.array(result)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--actions", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--timestep", type=float, default=None,
                        help="the timestep to halve (default: the calibrated one, phyplan_envs.contacts.TIMESTEP)")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    print(f"{'task':9s} {'dt ms':>6s} {'median cm':>9s} {'p90 cm':>7s} {'max cm':>7s} {'max cm (no 0.05 kg bob)':>24s}")
    for name in phyplan_envs.TASK_NAMES:
        env = phyplan_envs.PhyPlanEnv(name)
        space = env.action_space["controls"]
        reference = np.array(env.task.reference_construction)
        actions = [{"tools": reference, "controls": rng.uniform(space.low, space.high)} for _ in range(args.actions)]
        # Also every pendulum variant in slot 1, so the light bob is measured too.
        for _ in range(args.actions // 2):
            tools = reference.copy()
            tools[0] = rng.integers(7, 13)
            actions.append({"tools": tools, "controls": rng.uniform(space.low, space.high)})
        dt = args.timestep or env._scene.model.opt.timestep
        shift = 100 * np.linalg.norm(outcomes(name, actions, dt) - outcomes(name, actions, dt / 2), axis=1)
        light = np.array([a["tools"][0] == 10 for a in actions])
        print(f"{name:9s} {1000 * dt:6.2f} {np.median(shift):9.2f} {np.percentile(shift, 90):7.2f} "
              f"{shift.max():7.2f} {shift[~light].max():24.2f}")


if __name__ == "__main__":
    main()
