"""The shared evaluation harness: the same contexts for every agent, a fixed trial budget, results on disk.

The unit of work is one (split, agent, task, seed), described by :class:`UnitSpec` and run by
:func:`run_unit`, which writes one JSON file (see :mod:`phyplan_agents.eval.results`). :func:`run_sweep`
runs many units on any ``concurrent.futures.Executor``.

Per context the harness takes the goal of the context stream (:mod:`phyplan_agents.eval.contexts`),
resets the env to it, and plays up to ``trials`` real trials: ``act`` -> check the action ->
``env.step`` -> ``observe``, each recorded as a :class:`~phyplan_agents.eval.results.TrialRecord`
from the env's ``info``. The agent runs in its own process (:mod:`phyplan_agents.eval.agent_process`);
an agent that raises, hangs past the deadline, dies, returns a malformed action or breaks its
declared capabilities fails that context (recorded with the error) and the unit goes on with the
next one.
"""
from __future__ import annotations

import contextlib
import dataclasses
import datetime
import functools
import os
import platform
import sys
import tempfile
import threading
import time
from collections.abc import Iterable
from concurrent.futures import Executor, Future, as_completed
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from tqdm.auto import tqdm

import phyplan_envs
from phyplan_agents.eval import configuration, provenance, results
from phyplan_agents.eval.agent_process import AgentFailure, AgentProcess, CallResult, CountedEnvFactory, EntryPoint
from phyplan_agents.eval.contexts import CONTEXT_SEED, agent_seed, check_split, context_env_seed, context_goal
from phyplan_agents.eval.executors import InProcessExecutor
from phyplan_agents.eval.protocol import (AgentCapabilities, AgentProtocolError, Diagnostic, check_action,
                                          check_diagnostics, check_fit_record)

if TYPE_CHECKING:
    from phyplan_agents.eval.registry import AgentSpec

DEFAULT_TRIALS = 5  # the paper's budget of real trials per context


@dataclasses.dataclass(frozen=True)
class UnitSpec:
    """One (split, agent, task, seed): the unit of a sweep and of one result file.

    :param agent: the agent's name (the results folder).
    :param entry_point: builds the agent: a zero-argument callable or ``"module:attribute"``.
    :param task: a task name, e.g. ``"Launch"``.
    :param split: ``"dev"`` (tuning) or ``"test"`` (reporting): disjoint context streams.
    :param seed: the evaluation seed (fit and per-context agent seeds derive from it).
    :param contexts: contexts 0..contexts-1 are played.
    :param trials: real trials per context (the budget; the paper's is 5).
    :param fit_budget: real trials ``fit`` may spend (agents that train).
    :param trial_timeout_s: deadline of each ``reset``/``act``/``observe`` call.
    :param fit_timeout_s: deadline of building the agent and of ``fit``.
    :param results_root: the results folder.
    :param setting: ``"ideal"`` or ``"realistic"`` (the env's ``setting``); results are kept apart.
    :param test_seed: the seed of the test split's context stream (the dev split always uses
        :data:`CONTEXT_SEED`); a fresh one draws contexts no one has looked at.
    :param spec: the agent's registry entry, recorded with its configuration (None: an agent given
        only by its entry point).
    :param preset_record: the record of the leaderboard preset the unit belongs to, written in the
        result file (None: a unit run outside any preset).
    """

    agent: str
    entry_point: EntryPoint
    task: str
    split: str = "test"
    seed: int = 0
    contexts: int = 20
    trials: int = DEFAULT_TRIALS
    fit_budget: int = 0
    trial_timeout_s: float = 120.0
    fit_timeout_s: float = 3600.0
    results_root: str = str(results.DEFAULT_ROOT)
    setting: str = "ideal"
    test_seed: int = CONTEXT_SEED
    spec: AgentSpec | None = None
    # Left out of the hash (a dict has none): units are the keys of a sweep's bookkeeping.
    preset_record: dict[str, Any] | None = dataclasses.field(default=None, hash=False)

    def __post_init__(self):
        phyplan_envs.get_task(self.task)  # raises naming the registered tasks, or why this one did not load
        check_split(self.split)
        if self.setting not in phyplan_envs.SETTING_NAMES:
            raise ValueError(f"setting must be one of {phyplan_envs.SETTING_NAMES}, got {self.setting!r}")
        for name in ("seed", "fit_budget", "test_seed"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) < 0:
                raise ValueError(f"{name} must be a non-negative integer, got {getattr(self, name)!r}")
        for name in ("contexts", "trials"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) < 1:
                raise ValueError(f"{name} must be a positive integer, got {getattr(self, name)!r}")
        for name in ("trial_timeout_s", "fit_timeout_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)!r}")

    @property
    def env_id(self) -> str:
        return phyplan_envs.ENV_ID_OF[self.task]

    def make_env(self) -> gym.Env:
        """The env the unit's contexts are played on."""
        # Every context plays its whole budget, as the paper's evaluation does.
        return gym.make(self.env_id, max_trials=self.trials, setting=self.setting, terminate_on_success=False)

    @property
    def context_seed(self) -> int:
        """The seed of the unit's context stream."""
        return self.test_seed if self.split == "test" else CONTEXT_SEED

    def context_goal(self, index: int) -> np.ndarray:
        return context_goal(self.task, self.split, index, self.context_seed)

    def configuration(self, config: dict | None, weights: dict | None = None) -> dict[str, Any]:
        """The result file's ``configuration`` of the agent built with ``config`` (its ``agent.config``)
        that loads ``weights`` (:func:`~phyplan_agents.eval.configuration.weights_record` of its ``weights()``)."""
        spec = configuration.spec_record(self.spec) if self.spec is not None else \
            {"name": self.agent, "entry_point": str(self.entry_point)}
        return configuration.configuration_record(spec, str(self.entry_point), config, self.fit_budget, weights)

    @property
    def path(self) -> Path:
        return results.unit_path(results.setting_root(self.results_root, self.setting), self.split, self.agent,
                                 self.task, self.seed)

    @property
    def agent_output_dir(self) -> Path:
        """Where the agent's own files of this unit go, beside its results."""
        return results.agent_output_dir(self.path)

    def header(self) -> dict[str, Any]:
        """What a result file must agree on to be resumed or reused."""
        return {"schema": results.SCHEMA_VERSION, "agent": self.agent, "task": self.task, "env_id": self.env_id,
                "split": self.split, "setting": self.setting, "seed": self.seed, "trials": self.trials,
                "context_seed": self.context_seed, "fit_budget": self.fit_budget}


# --- the agent's side of a unit ---------------------------------------------------------------------
class _AgentSession:
    """The agent process of one unit: built and fitted on first use, rebuilt after it was killed.

    A failure while building or fitting fails every remaining context of the unit (retrying would
    only repeat it); a hang or crash in a context costs that context and a fresh, refitted process.
    """

    def __init__(self, unit: UnitSpec, counter_path: str, fits: list[dict], stored_configuration: dict | None):
        self._unit = unit
        self._counter_path = counter_path
        self.fits = fits
        #: The result file's ``configuration``: what the agent was built as (see :meth:`UnitSpec.configuration`).
        self.configuration = stored_configuration
        self._process: AgentProcess | None = None
        self._capabilities: AgentCapabilities | None = None
        self._setup_error: str | None = None
        #: CPU seconds of the agent's process in every call but ``fit`` (whose fit record holds its own).
        self.cpu_s = 0.0

    @property
    def capabilities(self) -> dict | None:
        """The agent's declared capabilities once it was built, as a JSON-ready dict."""
        return None if self._capabilities is None else dataclasses.asdict(self._capabilities)

    def start(self) -> AgentCapabilities:
        """The agent's capabilities, starting (and fitting) its process if none is running."""
        if self._setup_error is not None:
            raise AgentFailure(f"agent setup failed earlier in this unit: {self._setup_error}")
        if self._process is not None:
            return self._capabilities
        unit = self._unit
        self._process = AgentProcess(unit.entry_point, self._counter_path, output_dir=unit.agent_output_dir)
        try:
            self._capabilities, config, weights = self._call("build", timeout_s=unit.fit_timeout_s).value
            self._check_configuration(unit.configuration(config, weights))
            if self._capabilities.trains:
                self._fit()
        except (AgentFailure, AgentProtocolError) as error:
            self._setup_error = str(error)
            self.close()
            raise
        return self._capabilities

    def _check_configuration(self, built: dict) -> None:
        """Keep the configuration the agent was built as; refuse one that differs from the stored results'."""
        stored = self.configuration
        if stored is not None and stored["hash"] not in (None, built["hash"]):
            self.close()
            raise configuration.ConfigurationMismatch(
                f"{self._unit.path} holds results of {self._unit.agent} with configuration hash {stored['hash']}, "
                f"but the agent now builds with hash {built['hash']}; rerun with --force or choose another "
                "--results folder")
        self.configuration = built

    def _fit(self) -> None:
        unit = self._unit
        fit = {"wall_s": None, "real_trials": None, "budget": unit.fit_budget, "proxy_calls": None, "error": None,
               "cpu_s": None, "model": None}
        self.fits.append(fit)
        try:
            reply = self._call("fit", unit.env_id, unit.fit_budget, unit.seed,
                               CountedEnvFactory(unit.env_id, self._counter_path, unit.setting),
                               timeout_s=unit.fit_timeout_s)
            fit.update(wall_s=reply.wall_s, real_trials=reply.real_trials, proxy_calls=reply.proxy_calls,
                       cpu_s=reply.cpu_s)
            if reply.real_trials > unit.fit_budget:
                raise AgentProtocolError(f"fit() ran {reply.real_trials} real trials, over its budget of "
                                         f"{unit.fit_budget}")
            fit["model"] = check_fit_record(reply.value, reply.real_trials)
        except (AgentFailure, AgentProtocolError) as error:
            fit["error"] = str(error)
            raise

    def call(self, method: str, *args: Any) -> CallResult:
        """One evaluation call (reset, act, observe); it may not run real trials of its own."""
        reply = self._call(method, *args, timeout_s=self._unit.trial_timeout_s)
        if reply.real_trials:
            raise AgentProtocolError(f"the agent ran {reply.real_trials} real trials inside {method}(); "
                                     "real trials come only from the harness's budget (return an action)")
        return reply

    def diagnostics(self) -> dict[str, Diagnostic] | None:
        """The agent's ``diagnostics()`` for the context just played; ``None`` when it has no process."""
        if self._process is None:
            return None
        return check_diagnostics(self.call("diagnostics").value)

    def _call(self, method: str, *args: Any, timeout_s: float) -> CallResult:
        try:
            reply = self._process.call(method, *args, timeout_s=timeout_s)
        except AgentFailure:
            if not self._process.is_alive():  # killed at its deadline, or crashed: start afresh next time
                self.close()
            raise
        if method != "fit":
            self.cpu_s += reply.cpu_s
        return reply

    def close(self) -> None:
        if self._process is not None:
            self._process.close()
            self._process = None


# --- one context --------------------------------------------------------------------------------------
def _play_context(session: _AgentSession, env: gym.Env, unit: UnitSpec, index: int) -> dict[str, Any]:
    goal = unit.context_goal(index)
    seed = agent_seed(unit.seed, unit.task, unit.split, index)
    obs, _ = env.reset(seed=context_env_seed(unit.task, unit.split, index, unit.context_seed), options={"goal": goal})
    record: dict[str, Any] = {"index": index, "goal": goal.tolist(), "agent_seed": seed, "status": "ok",
                              "error": None, "reset_s": None, "reset_proxy_calls": None, "diagnostics": None,
                              "agent_cpu_s": None, "harness_cpu_s": None,
                              "trials": []}  # filled once the context is over (their places among the keys kept)
    # CPU time, beside the wall time of the agent's calls: what a run of the context cost the machine
    # (the agent's process, building it included, and the harness's: the env's trials and camera).
    agent_cpu_start, harness_cpu_start = session.cpu_s, time.process_time()
    description = env.unwrapped.description
    trials: list[results.TrialRecord] = []
    try:
        capabilities = session.start()
        reply = session.call("reset", description, obs, seed)
        record.update(reset_s=reply.wall_s, reset_proxy_calls=reply.proxy_calls)
        for number in range(1, unit.trials + 1):
            reply = session.call("act", obs)
            # The protocol's check, for its own error; the env plays the same action and reports it in info.
            check_action(description, capabilities, reply.value)
            act_s, act_proxy_calls = reply.wall_s, reply.proxy_calls
            try:
                obs, reward, terminated, truncated, info = env.step(reply.value)
            except Exception as error:
                raise AgentFailure(f"env.step raised {type(error).__name__}: {error}") from None
            trial = results.TrialRecord.from_step(number, reward, info, act_s)
            trials.append(trial)
            # The agent learns what it commanded (after clipping), never what the env executed.
            reply = session.call("observe", trial.commanded_action(), trial.reward, info["outcome"].copy(), obs)
            trial.observe_s, trial.proxy_calls = reply.wall_s, act_proxy_calls + reply.proxy_calls
            if terminated or truncated:
                break
        record["diagnostics"] = session.diagnostics()
    except (AgentFailure, AgentProtocolError) as failure:
        record.update(status="failed", error=str(failure))
        with contextlib.suppress(AgentFailure, AgentProtocolError):  # the context records its first error
            record["diagnostics"] = session.diagnostics()
    record.update(agent_cpu_s=session.cpu_s - agent_cpu_start, harness_cpu_s=time.process_time() - harness_cpu_start,
                  trials=[trial.to_json() for trial in trials])
    return record


# --- one unit -------------------------------------------------------------------------------------------
@dataclasses.dataclass
class _StoredUnit:
    """What is already on disk for a unit: finished contexts by index, fit runs, declared capabilities,
    the agent's configuration."""

    contexts: dict[int, dict]
    fits: list[dict]
    capabilities: dict | None
    configuration: dict | None


def _stored_unit(unit: UnitSpec) -> _StoredUnit:
    """The unit's file and partial folder, merged, after checking they belong to this configuration."""
    stored = _StoredUnit({}, [], None, None)
    path = unit.path
    if path.exists():
        data = results.read_json(path)
        _check_compatible(path, data["header"], unit)
        stored.contexts.update((c["index"], c) for c in data["contexts"])
        stored.fits += data["fits"]
        stored.capabilities = data["capabilities"]
        stored.configuration = data.get("configuration")
    header_file, agent_file = results.partial_header_file(path), results.partial_agent_file(path)
    if header_file.exists():
        _check_compatible(results.partial_dir(path), results.read_json(header_file), unit)
        if agent_file.exists():
            agent = results.read_json(agent_file)
            stored.fits = agent["fits"]  # a resumed run writes every fit run so far
            stored.capabilities = agent["capabilities"]
            stored.configuration = agent.get("configuration") or stored.configuration
        for file in results.partial_context_files(path):
            context = results.read_json(file)
            stored.contexts[context["index"]] = context
    for index, context in stored.contexts.items():
        if not np.allclose(context["goal"], unit.context_goal(index)):
            raise ValueError(f"{path}: context {index} was played at goal {context['goal']}, which is not "
                             "this benchmark's context any more; rerun with --force")
    return stored


def _check_compatible(where: Path, header: dict, unit: UnitSpec) -> None:
    expected = unit.header()
    differing = {key: (header.get(key), value) for key, value in expected.items() if header.get(key) != value}
    if differing:
        details = ", ".join(f"{key}: stored {old!r}, requested {new!r}" for key, (old, new) in differing.items())
        raise ValueError(f"{where} holds results of another configuration ({details}); "
                         "rerun with --force or choose another --results folder")


def run_unit(unit: UnitSpec, force: bool = False, progress: bool = False) -> Path:
    """Play every missing context of ``unit`` and write its result file; return the file's path.

    Contexts already on disk are kept (a rerun resumes, or skips a finished unit); ``force``
    deletes them first. Each finished context is written at once, so an interruption loses at
    most the context in progress.
    """
    path = unit.path
    if force:
        results.remove_unit(path)
    stored = _stored_unit(unit)
    missing = [index for index in range(unit.contexts) if index not in stored.contexts]
    if not missing and path.exists():
        return path
    results.write_json_atomic(results.partial_header_file(path), unit.header())
    started = _now()
    env = unit.make_env()
    counter_descriptor, counter_path = tempfile.mkstemp(prefix="phyplan-real-trials-")
    os.close(counter_descriptor)
    session = _AgentSession(unit, counter_path, fits=list(stored.fits), stored_configuration=stored.configuration)
    try:
        for index in tqdm(missing, desc=f"{unit.agent}/{unit.task}/seed{unit.seed}", disable=_bar_off(progress),
                          leave=False):
            stored.contexts[index] = _play_context(session, env, unit, index)
            results.write_json_atomic(results.context_file(path, index), stored.contexts[index])
            stored.capabilities = session.capabilities or stored.capabilities
            results.write_json_atomic(results.partial_agent_file(path), {
                "fits": session.fits, "capabilities": stored.capabilities, "configuration": session.configuration})
    finally:
        session.close()
        env.close()
        os.unlink(counter_path)
    results.write_json_atomic(path, {
        "header": unit.header(),
        "run": {"started": started, "finished": _now(), "host": platform.node(),
                "agent_entry_point": str(unit.entry_point), "software": provenance.software_versions()},
        "preset": unit.preset_record,
        # An agent that was never built has no known configuration: its hash is None.
        "configuration": session.configuration or {**unit.configuration(None), "config": None, "hash": None},
        "capabilities": stored.capabilities,
        "fits": session.fits,
        "contexts": [stored.contexts[index] for index in sorted(stored.contexts)],
    })
    results.remove_partials(path)
    return path


def _bar_off(progress: bool) -> bool | None:
    # tqdm's None: drawn on a terminal only, so a log file gets no carriage-return redraws.
    return None if progress else True


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


# --- many units -------------------------------------------------------------------------------------------
class SweepError(RuntimeError):
    """Some units of a sweep could not run (the others finished); ``failures`` maps unit -> error."""

    def __init__(self, failures: dict[UnitSpec, BaseException]):
        self.failures = failures
        lines = [f"{u.agent}/{u.task}/seed{u.seed}: {type(e).__name__}: {e}" for u, e in failures.items()]
        super().__init__(f"{len(failures)} unit(s) failed:\n" + "\n".join(lines))


def run_sweep(units: Iterable[UnitSpec], executor: Executor | None = None, force: bool = False,
              progress: bool = True) -> list[Path]:
    """Run ``units`` on ``executor`` (default: in this process) and return their result files (in the
    order of ``units``; the units that train are submitted first, the others after them in their order).

    Finished units are skipped (by :func:`run_unit`, in the worker) unless ``force``. A unit that
    cannot run (e.g. a results folder of another configuration) does not stop the others; they are
    reported together in a :class:`SweepError` at the end.

    With ``progress``, a progress bar is drawn on a terminal, and a log (stdout or stderr not a
    terminal) gets what the sweep resumes and one line per finished unit instead (see :class:`_SweepLog`).
    """
    units = list(units)
    executor = executor or InProcessExecutor()
    # Worker processes drawing their own bars would garble the terminal: only in-process units do.
    context_bars = progress and isinstance(executor, InProcessExecutor)
    log = _SweepLog(units, force) if progress else None
    failures: dict[UnitSpec, BaseException] = {}
    with tqdm(total=len(units), desc="units", disable=_bar_off(progress and len(units) > 1)) as bar:
        def unit_done(unit: UnitSpec, future: Future) -> None:
            bar.update()
            if log is not None:
                log.finished(unit, future)

        futures = {}
        # Units that train first: a fit is the longest part of a sweep, and a long unit started last
        # would keep one worker busy while the others had nothing left to run. An in-process executor
        # runs each unit right here, inside submit.
        for unit in sorted(units, key=lambda unit: unit.fit_budget == 0):
            future = executor.submit(run_unit, unit, force, context_bars)
            future.add_done_callback(functools.partial(unit_done, unit))
            futures[future] = unit
        for future in as_completed(futures):
            if future.exception() is not None:
                failures[futures[future]] = future.exception()
    if failures:
        raise SweepError(failures)
    return [unit.path for unit in units]


def _unit_name(unit: UnitSpec) -> str:
    return f"{unit.agent}/{unit.task}/seed{unit.seed} ({unit.setting} setting)"


class _SweepLog:
    """What a sweep tells a log: at the start, the units finished already and those it resumes ("10/30
    contexts done"); then, unless a terminal shows the progress bar and reads stdout, one line per
    finished unit (its regret, its time, units done of all, and the time left at this pace)."""

    def __init__(self, units: list[UnitSpec], force: bool):
        self._total = len(units)
        self._started = time.monotonic()
        self._per_unit_lines = not (sys.stdout.isatty() and sys.stderr.isatty())
        done = {unit: 0 if force else _contexts_done(unit) for unit in units}
        # run_unit returns these at once, leaving their files as they are.
        self._kept = {unit for unit in units if done[unit] >= unit.contexts and unit.path.exists()}
        self._done = len(self._kept)
        self._lock = threading.Lock()  # pool executors call back from their own threads
        if self._kept:
            print(f"{len(self._kept)} of {self._total} units are finished already and kept (--force redoes them)",
                  flush=True)
        for unit, contexts in done.items():
            if 0 < contexts < unit.contexts:
                print(f"resuming {_unit_name(unit)}: {contexts}/{unit.contexts} contexts done", flush=True)

    def finished(self, unit: UnitSpec, future: Future) -> None:
        """Report one unit that ended (an already finished one is not repeated)."""
        if not self._per_unit_lines or (unit in self._kept and future.exception() is None):
            return
        with self._lock:
            self._done += 1
            ran = self._done - len(self._kept)
            left_s = (time.monotonic() - self._started) / ran * (self._total - self._done)
            where = f"[{self._done}/{self._total} units, " + \
                (f"about {format_duration(left_s)} left]" if self._done < self._total else "all done]")
            if future.exception() is not None:
                error = future.exception()
                print(f"{where} {_unit_name(unit)}: could not run: {type(error).__name__}: "
                      f"{str(error).splitlines()[0]}", flush=True)
                return
            data = results.read_json(unit.path)
            headline = results.unit_headline(data, unit.contexts)
            seconds = results.unit_wall_s(data)
            print(f"{where} {_unit_name(unit)}: regret {headline.regret_mean:.3f} after {headline.budget} trials, "
                  f"{headline.failed}/{headline.runs} contexts failed, {seconds:.0f} s", flush=True)


def _contexts_done(unit: UnitSpec) -> int:
    """How many of ``unit``'s contexts are on disk (0 when its files cannot be used: the unit reports why)."""
    try:
        return sum(1 for index in _stored_unit(unit).contexts if index < unit.contexts)
    except (ValueError, KeyError, OSError):
        return 0


def format_duration(seconds: float) -> str:
    """A duration in the unit that reads best: seconds, minutes or hours."""
    if seconds < 120:
        return f"{seconds:.0f} s"
    return f"{seconds / 60:.0f} min" if seconds < 7200 else f"{seconds / 3600:.1f} h"
