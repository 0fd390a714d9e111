"""PhyPlan's figures, after the paper's:

* ``fig5_gflownet_top3.png`` (Fig. 5): during the GFlowNet's training in one context, the probability
  of the three constructions it ends up ranking first, against the training step, with the
  probabilities it is trained towards, ``exp(beta R) / sum exp(beta R)`` (dashed).
* ``fig11_adaptation.png`` (Fig. 11): the outcome xy relative to the goal over the trials of a few
  contexts, PhyPlan (GP adaptation) beside PhyPlan-NoAdapt (a context stops at its first success).
* ``fig12_soft_vs_conventional.png`` (Fig. 12), only with ``--results``: best-so-far regret per
  trial of ``phyplan`` and ``phyplan-convmcts`` from the harness's result files.

Run::

    python examples/phyplan_figures.py --out figures
    python examples/phyplan_figures.py --out figures --fig11-task Bounce --results results
"""
from __future__ import annotations

import argparse
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import phyplan_envs  # noqa: E402
from phyplan_agents import TaskDescription  # noqa: E402
from phyplan_agents.eval import results  # noqa: E402
from phyplan_agents.eval.contexts import context_goal  # noqa: E402
from phyplan_agents.phyplan.agent import PhyPlanAgent, PhyPlanNoAdaptAgent  # noqa: E402
from phyplan_envs.catalog import tool_variant  # noqa: E402


def construction_name(task: TaskDescription, construction) -> str:
    """``pendulum_12 + bridge_13``, with material choices as ``name=friction``."""
    n_slots = len(task.slots)
    names = [tool_variant(int(o)).name for o in construction[:n_slots]]
    names += [f"{choice.name}={choice.frictions[int(i)]}" for choice, i in zip(task.material_choices, construction[n_slots:])]
    return " + ".join(names)


def _start(task_name: str, index: int, trials: int = 5):
    env = gym.make(phyplan_envs.ENV_ID_OF[task_name], max_trials=trials)
    goal = context_goal(task_name, "test", index)
    obs, _ = env.reset(options={"goal": goal})
    return env, goal, obs


def gflownet_figure(out: Path, task_name: str, index: int, seed: int) -> Path:
    """Fig. 5: the final top-3 constructions' probabilities during training (one context)."""
    env, goal, obs = _start(task_name, index)
    agent = PhyPlanAgent()
    steps, history = [], []
    agent.gflownet_callback = lambda step, model: (steps.append(step), history.append(model.distribution()[1]))
    agent.reset(env.unwrapped.description, obs, seed)
    constructions, final = agent.gflownet.distribution()
    rewards = agent.construction_reward(constructions)  # cached: all but the never-sampled ones
    target = np.exp(agent.config.gflownet.beta * (rewards - rewards.max()))
    target /= target.sum()
    history = np.array(history)
    figure, axis = plt.subplots(figsize=(7, 4))
    for rank, column in enumerate(np.argsort(-final)[:3]):
        name = construction_name(env.unwrapped.description, constructions[column])
        line, = axis.plot(steps, history[:, column], label=f"#{rank + 1} {name} (R = {rewards[column]:.2f})")
        axis.axhline(target[column], color=line.get_color(), linestyle="--", linewidth=0.8)
    axis.set(xlabel="GFlowNet training step (trajectory balance)", ylabel="P(construction); dashed: its target",
             title=f"{task_name}, test context {index}: the final top-3 of {len(constructions)} constructions")
    axis.legend(fontsize=8)
    path = out / "fig5_gflownet_top3.png"
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)
    return path


def _outcomes(agent, task_name: str, index: int, trials: int, seed: int) -> np.ndarray:
    """The outcome xy minus the goal of each trial of one context (until success or the budget)."""
    env, goal, obs = _start(task_name, index, trials)
    agent.reset(env.unwrapped.description, obs, seed)
    offsets = []
    for _ in range(trials):
        action = agent.act(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        offsets.append(info["outcome"] - goal)
        agent.observe(action, reward, info["outcome"], obs)
        if terminated or truncated:
            break
    return np.array(offsets)


def adaptation_figure(out: Path, task_name: str, contexts: int, trials: int, seed: int) -> Path:
    """Fig. 11: outcomes relative to the goal over the trials, with and without the GP correction."""
    figure, axes = plt.subplots(1, 2, figsize=(10, 5), sharex=True, sharey=True)
    half = gym.make(phyplan_envs.ENV_ID_OF[task_name]).unwrapped.description.goal.half_size
    for axis, (label, agent) in zip(axes, [("PhyPlan (GP adaptation)", PhyPlanAgent()),
                                           ("PhyPlan-NoAdapt", PhyPlanNoAdaptAgent())]):
        for index in range(contexts):
            offsets = _outcomes(agent, task_name, index, trials, seed)
            axis.plot(offsets[:, 0], offsets[:, 1], color="0.8", linewidth=0.8, zorder=1)
            points = axis.scatter(offsets[:, 0], offsets[:, 1], c=np.arange(1, len(offsets) + 1), cmap="viridis",
                                  vmin=1, vmax=trials, s=25, zorder=2)
        axis.add_patch(plt.Rectangle((-half, -half), 2 * half, 2 * half, fill=False, color="red"))
        axis.set(title=label, xlabel="x - goal x (m)", ylabel="y - goal y (m)", aspect="equal")
    figure.colorbar(points, ax=axes, label="trial")
    figure.suptitle(f"{task_name}: outcomes relative to the goal (red square), {contexts} test contexts")
    path = out / "fig11_adaptation.png"
    figure.savefig(path, dpi=120)
    plt.close(figure)
    return path


def soft_vs_conventional_figure(out: Path, root: Path, task_name: str, split: str, seed: int) -> Path | None:
    """Fig. 12: best-so-far regret per trial of soft (phyplan) and conventional (phyplan-convmcts) MCTS."""
    figure, axis = plt.subplots(figsize=(6, 4))
    for agent in ("phyplan", "phyplan-convmcts"):
        path = results.unit_path(root, split, agent, task_name, seed)
        if not path.exists():
            plt.close(figure)
            return None
        data = results.read_json(path)
        budget = data["header"]["trials"]
        curves = np.array([results.regret_curve(c, budget) for c in data["contexts"] if c["status"] == "ok"], float)
        mean, error = curves.mean(axis=0), curves.std(axis=0) / np.sqrt(len(curves))
        trials = np.arange(1, budget + 1)
        axis.plot(trials, mean, marker="o", label=agent)
        axis.fill_between(trials, mean - error, mean + error, alpha=0.2)
    axis.set(xlabel="trial", ylabel="best-so-far regret (mean +- SE)", title=f"{task_name} ({split}): soft vs mean backup")
    axis.legend()
    path = out / "fig12_soft_vs_conventional.png"
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, required=True, help="folder for the PNG files")
    parser.add_argument("--fig5-task", default="Bridge", help="task of the GFlowNet figure (default: Bridge, as the paper)")
    parser.add_argument("--fig5-context", type=int, default=0, help="test context index of the GFlowNet figure")
    parser.add_argument("--fig11-task", default="Bridge",
                        help="task of the adaptation figure (default: Bridge; the paper's Bounce mostly succeeds at "
                             "the first trial here, with or without adaptation)")
    parser.add_argument("--fig11-contexts", type=int, default=6, help="test contexts in the adaptation figure")
    parser.add_argument("--fig11-trials", type=int, default=5, help="trials per context (the benchmark's budget: 5)")
    parser.add_argument("--results", type=Path, help="harness results folder: also draw Fig. 12 from it")
    parser.add_argument("--fig12-task", default="Ricochet", help="task of the Fig. 12 curves (default: Ricochet)")
    parser.add_argument("--split", default="test", help="split of the Fig. 12 results")
    parser.add_argument("--seed", type=int, default=0, help="the agents' seed")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    print(gflownet_figure(args.out, args.fig5_task, args.fig5_context, args.seed))
    print(adaptation_figure(args.out, args.fig11_task, args.fig11_contexts, args.fig11_trials, args.seed))
    if args.results is not None:
        print(soft_vs_conventional_figure(args.out, args.results, args.fig12_task, args.split, args.seed)
              or f"no phyplan / phyplan-convmcts results for {args.fig12_task} in {args.results}")


if __name__ == "__main__":
    main()
