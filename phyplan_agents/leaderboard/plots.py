"""The leaderboard's figures: regret after each trial, and regret against reasoning time (paper Fig. 9),
without and with the training share."""
from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from phyplan_agents.leaderboard.aggregate import AgentRow


def pyplot():
    """matplotlib's pyplot on the file-only Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_regret_vs_trial(path: Path, rows: Sequence[AgentRow], tasks: Sequence[str]) -> None:
    """Best-so-far regret after each trial (mean +- SE over contexts), one panel per task."""
    plt = pyplot()
    figure, axes = plt.subplots(1, len(tasks), figsize=(3.2 * len(tasks), 3.2), squeeze=False, sharex=True)
    for axis, task in zip(axes[0], tasks):
        for row in rows:
            cell = row.cells[task]
            if not cell.has_results:
                continue
            trials = np.arange(1, cell.budget + 1)
            (line,) = axis.plot(trials, cell.regret_curve, marker="o", label=row.name)
            axis.fill_between(trials, cell.regret_curve - cell.regret_curve_se,
                              cell.regret_curve + cell.regret_curve_se, color=line.get_color(), alpha=0.2)
        axis.set(title=task, xlabel="trial")
        axis.xaxis.get_major_locator().set_params(integer=True)
    axes[0][0].set_ylabel("regret (1 - best reward so far)")
    # Every agent's line, wherever it is (the last task may have none); a table without results names nothing.
    labelled = {label: handle for axis in axes[0] for handle, label in zip(*axis.get_legend_handles_labels())}
    if labelled:
        axes[0][-1].legend(labelled.values(), labelled.keys(), fontsize="small")
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def plot_regret_vs_time(path: Path, rows: Sequence[AgentRow], tasks: Sequence[str],
                        with_training: bool = False) -> None:
    """The paper's Fig. 9: regret after t trials against the cumulative reasoning time, both averaged
    over the tasks (an agent is drawn when it has results, and a completed context to time, on
    every task). ``with_training`` adds each context's share of the per-task training to its time
    (time to solution); an agent whose training time is unknown (a cached model) is then left out,
    and the figure names it."""
    plt = pyplot()
    figure, axis = plt.subplots(figsize=(5, 3.6))
    unknown_training = []
    for row in rows:
        cells = [row.cells[task] for task in tasks]
        if not (row.complete(tasks) and all(len(cell.cumulative_reasoning_s) for cell in cells)):
            continue
        time = np.mean([cell.cumulative_reasoning_s for cell in cells], axis=0)
        if with_training:
            training = row.mean_training_share_s(tasks)
            if not math.isfinite(training):
                unknown_training.append(row.name)
                continue
            time = time + training
        regret = np.mean([cell.regret_curve for cell in cells], axis=0)
        axis.plot(time, regret, marker="o", label=row.name)
    if with_training:
        xlabel, title = ("training share + cumulative reasoning time per context (s)",
                         "Regret vs time to solution (training counted)")
    else:
        xlabel, title = ("cumulative reasoning time per context (s)",
                         "Regret vs reasoning time (act + observe; training not counted)")
    axis.set(xscale="log", xlabel=xlabel, ylabel="mean regret over tasks", title=title)
    axis.title.set_fontsize("medium")
    if unknown_training:
        figure.text(0.01, 0.01, f"not drawn, training time unknown (cached model): {', '.join(unknown_training)}",
                    fontsize="x-small")
    if axis.lines:
        axis.legend(fontsize="small")
    figure.tight_layout(rect=(0, 0.04 if unknown_training else 0, 1, 1))
    figure.savefig(path, dpi=120)
    plt.close(figure)
