"""The proxy's speed-up over MuJoCo at the batch sizes PhyPlan really uses, and its accuracy on PhyPlan's actions.

    taskset -c 1 python benchmarks/proxy_speed.py --contexts 10 --repeats 5 --json results/proxy_speed.json

Per task, the ``phyplan`` agent plays ``--contexts`` dev contexts (the harness's goals and agent
seeds) in this process, with its proxy recording every call it makes: the rows (candidate actions)
of each call and the actions themselves. Then, on the same process and thread:

* **Rows per call**: the distribution of the batch sizes the searches passed to the proxy.
* **Speed at those sizes**: for the calls at the median, 90th percentile and maximum size, for
  batches of 1 (the median call's first ``--real-sample`` rows, one call each: the proxy's fixed
  cost per call) and for 4096 rows (the median call's, repeated: the proxy's throughput limit), the
  proxy's time for the batch against MuJoCo's time for the same actions (up to ``--real-sample`` of
  its rows run as real trials, scaled to the batch). The
  ratio is ``rows x (MuJoCo time per trial) / (proxy time of the call)``; each time is the median
  CPU time (``time.process_time``) of ``--repeats`` repetitions, so that ratios, not absolute times,
  are what survives a loaded machine.
* **Speed over a context**: every recorded call of the first context replayed, its total proxy time
  against its total rows at MuJoCo's time per trial (on ``--real-sample`` of those rows, drawn
  uniformly): the speed-up the planner actually gets.
* **Accuracy on PhyPlan's actions**: the landing error |p_proxy - p_real| (median and 90th
  percentile) of the plans of its top-3 candidates at ``reset`` (each the result of a full control
  search, run in MuJoCo for the context's goal) and of every action it played (the real outcome is
  the trial's).
  ``benchmarks/proxy_accuracy.py`` gives the errors on random and on good (real R >= 0.5) actions.
"""
from __future__ import annotations

import argparse
import json
import time
from dataclasses import asdict, dataclass

import gymnasium as gym
import numpy as np
import torch

import phyplan_envs
from phyplan_agents.eval.contexts import agent_seed, context_goal
from phyplan_agents.phyplan.agent import PhyPlanAgent
from phyplan_agents.phyplan.proxy import Proxy, make_proxy
from proxy_accuracy import run_real

LARGE_BATCH = 4096


@dataclass
class Call:
    """One recorded proxy call: its candidate actions and goals."""

    tools: np.ndarray
    controls: np.ndarray
    goal: np.ndarray

    @property
    def rows(self) -> int:
        return len(self.tools)

    def subset(self, rows: slice | np.ndarray) -> Call:
        return Call(self.tools[rows], self.controls[rows], self.goal[rows])


def record_calls(proxy: Proxy) -> list[Call]:
    """Make ``proxy`` append every call of ``outcomes`` (which ``rewards`` goes through) to the returned list."""
    calls: list[Call] = []
    outcomes = proxy.outcomes

    def recording(tools, controls, goal=None):
        tools, controls = np.asarray(tools), np.asarray(controls)
        goals = np.broadcast_to(np.asarray(goal, dtype=float), (len(tools), 2)).copy()
        calls.append(Call(tools.copy(), controls.copy(), goals))
        return outcomes(tools, controls, goal)

    proxy.outcomes = recording
    return calls


@dataclass
class SizeTiming:
    """Proxy against MuJoCo on one batch of candidate actions."""

    label: str
    rows: int
    proxy_s: float
    real_s_per_trial: float

    @property
    def speedup(self) -> float:
        return self.rows * self.real_s_per_trial / self.proxy_s


@dataclass
class TaskSpeed:
    task: str
    calls_per_context: float
    rows_per_call: dict[str, float]
    histogram: dict[str, int]
    sizes: list[SizeTiming]
    context_proxy_s: float
    context_rows: int
    context_speedup: float
    planned: int
    planned_median_error_m: float
    planned_p90_error_m: float
    played: int
    played_median_error_m: float
    played_p90_error_m: float
    contexts_solved: int


def median_cpu_time(run, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        started = time.process_time()
        run()
        times.append(time.process_time() - started)
    return float(np.median(times))


def real_time_per_trial(env, call: Call, sample: int, repeats: int) -> float:
    rows = call.subset(slice(0, sample))

    def run():
        for tools, controls, goal in zip(rows.tools, rows.controls, rows.goal):
            run_real(env, tools, controls, goal)

    return median_cpu_time(run, repeats) / rows.rows


def histogram(sizes: np.ndarray) -> dict[str, int]:
    edges = [1, 2, 11, 101, 1001, 10001, np.inf]
    counts, _ = np.histogram(sizes, bins=edges)
    return {f"{int(lo)}-{int(hi) - 1 if np.isfinite(hi) else 'inf'}": int(n)
            for lo, hi, n in zip(edges, edges[1:], counts)}


@dataclass
class RealAction:
    """An action PhyPlan planned, with its goal and its real (MuJoCo) outcome."""

    action: Call
    outcome: np.ndarray


def _single(action, goal: np.ndarray) -> Call:
    return Call(np.asarray(action["tools"])[None], np.asarray(action["controls"])[None], goal[None])


def play_contexts(task: str, contexts: int) -> tuple[list[list[Call]], list[RealAction], list[RealAction], int]:
    """PhyPlan on ``contexts`` dev contexts: its proxy calls per context, its candidates' plans at
    ``reset`` and the actions it played (with their real outcomes), and the contexts it solved."""
    env = gym.make(phyplan_envs.ENV_ID_OF[task])
    plan_env = gym.make(phyplan_envs.ENV_ID_OF[task], max_trials=10 ** 9)  # runs the plans it did not play
    plan_env.reset(seed=0)
    description = env.unwrapped.description
    agent = PhyPlanAgent()
    agent.proxies[description.env_id] = proxy = make_proxy(description)
    calls = record_calls(proxy)
    per_context, planned, played, solved = [], [], [], 0
    for index in range(contexts):
        start = len(calls)
        goal = context_goal(task, "dev", index)
        obs, _ = env.reset(options={"goal": goal})
        agent.reset(description, obs, seed=agent_seed(0, task, "dev", index))
        for construction in agent.candidates:
            action = _single(agent.planner.action(construction, agent.plans[construction].unit), goal)
            planned.append(RealAction(action, run_real(plan_env, action.tools[0], action.controls[0], goal)))
        for _ in range(5):
            action = agent.act(obs)
            obs, reward, terminated, truncated, info = env.step(action)
            played.append(RealAction(_single(action, goal), np.asarray(info["outcome"])))
            agent.observe(action, reward, info["outcome"], obs)
            if terminated or truncated:
                solved += bool(info["success"])
                break
        per_context.append(calls[start:])
    env.close()
    plan_env.close()
    return per_context, planned, played, solved


def measure(task: str, contexts: int, repeats: int, real_sample: int, seed: int) -> TaskSpeed:
    per_context, planned, played, solved = play_contexts(task, contexts)
    calls = [call for context in per_context for call in context]
    sizes = np.array([call.rows for call in calls])
    env = gym.make(phyplan_envs.ENV_ID_OF[task], max_trials=10 ** 9)
    env.reset(seed=seed)
    proxy = make_proxy(env.unwrapped.description)

    def time_batch(label: str, call: Call) -> SizeTiming:
        proxy_s = median_cpu_time(lambda: proxy.outcomes(call.tools, call.controls, call.goal), repeats)
        return SizeTiming(label, call.rows, proxy_s, real_time_per_trial(env, call, real_sample, repeats))

    def time_single_rows(call: Call) -> SizeTiming:
        """Batches of 1: the first rows of ``call``, one proxy call each (the fixed cost of a call)."""
        rows = [call.subset(slice(i, i + 1)) for i in range(min(real_sample, call.rows))]
        proxy_s = median_cpu_time(lambda: [proxy.outcomes(r.tools, r.controls, r.goal) for r in rows], repeats)
        return SizeTiming("1", 1, proxy_s / len(rows), real_time_per_trial(env, call, real_sample, repeats))

    order = np.argsort(sizes, kind="stable")
    median_call = calls[order[len(order) // 2]]
    tiled = median_call.subset(np.resize(np.arange(median_call.rows), LARGE_BATCH))  # its actions, repeated
    timings = [time_single_rows(median_call), time_batch("median", median_call),
               time_batch("p90", calls[order[int(0.9 * (len(order) - 1))]]), time_batch("max", calls[order[-1]]),
               time_batch(str(LARGE_BATCH), tiled)]

    # The first context's calls replayed: what the proxy cost the planner, against MuJoCo's time per
    # trial on ``real_sample`` of the same rows, drawn uniformly from all of them.
    first = per_context[0]
    context_proxy_s = median_cpu_time(lambda: [proxy.outcomes(c.tools, c.controls, c.goal) for c in first], repeats)
    every_row = Call(*(np.concatenate([getattr(c, name) for c in first]) for name in ("tools", "controls", "goal")))
    context_rows = every_row.rows
    sample = np.random.default_rng(seed).choice(context_rows, min(real_sample, context_rows), replace=False)
    real_per_trial = real_time_per_trial(env, every_row.subset(sample), real_sample, repeats)

    def errors(actions: list[RealAction]) -> np.ndarray:
        predicted = np.array([proxy.outcomes(a.action.tools, a.action.controls, a.action.goal)[0] for a in actions])
        return np.linalg.norm(predicted - np.array([a.outcome for a in actions]), axis=1)

    planned_errors, played_errors = errors(planned), errors(played)
    env.close()
    return TaskSpeed(task, len(calls) / contexts,
                     {"median": float(np.median(sizes)), "p90": float(np.percentile(sizes, 90)),
                      "max": int(sizes.max()), "mean": float(sizes.mean())},
                     histogram(sizes), timings, context_proxy_s, context_rows,
                     context_rows * real_per_trial / context_proxy_s,
                     len(planned), float(np.median(planned_errors)), float(np.percentile(planned_errors, 90)),
                     len(played), float(np.median(played_errors)), float(np.percentile(played_errors, 90)), solved)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(phyplan_envs.TASK_NAMES))
    parser.add_argument("--contexts", type=int, default=10, help="dev contexts PhyPlan plays per task")
    parser.add_argument("--repeats", type=int, default=5, help="timing repetitions (the median is kept)")
    parser.add_argument("--real-sample", type=int, default=20, help="rows of a batch run in MuJoCo to time it")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", help="also write the reports to this file")
    args = parser.parse_args(argv)
    if args.contexts < 1 or args.repeats < 1 or args.real_sample < 1:
        parser.error(f"--contexts, --repeats and --real-sample must be >= 1, got {args.contexts}, {args.repeats}, "
                     f"{args.real_sample}")
    torch.set_num_threads(1)
    reports = []
    for task in args.tasks:
        report = measure(task, args.contexts, args.repeats, args.real_sample, args.seed)
        reports.append(report)
        print(f"{task}: {report.calls_per_context:.1f} calls/context, rows per call {report.rows_per_call}, "
              f"histogram {report.histogram}")
        for t in report.sizes:
            print(f"  batch {t.label:>6} ({t.rows:5d} rows): proxy {t.proxy_s * 1e3:8.1f} ms, "
                  f"MuJoCo {t.real_s_per_trial * 1e3:6.1f} ms/trial, speed-up {t.speedup:8.1f}x")
        print(f"  first context replayed: {report.context_rows} rows, proxy {report.context_proxy_s:.2f} s, "
              f"speed-up {report.context_speedup:.0f}x; landing error median / p90: {report.planned} plans at "
              f"reset {report.planned_median_error_m * 100:.1f} / {report.planned_p90_error_m * 100:.1f} cm, "
              f"{report.played} played {report.played_median_error_m * 100:.1f} / "
              f"{report.played_p90_error_m * 100:.1f} cm; {report.contexts_solved}/{args.contexts} contexts solved",
              flush=True)
    if args.json:
        with open(args.json, "w") as handle:
            json.dump([asdict(r) | {"speedups": {t.label: t.speedup for t in r.sizes}} for r in reports], handle,
                      indent=1)


if __name__ == "__main__":
    main()
