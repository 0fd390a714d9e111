"""Running an agent in its own process, with a deadline on every call and a count of its real trials.

The harness keeps the real environment in its own process and talks to the agent through a pipe.
Separate processes give three guarantees a thread cannot: a hung agent is killed at its deadline
(whatever it is stuck in), a crashing agent (even a segfault) only loses its context, and the agent
never holds a reference to the env the harness scores.

Real trials are counted by the envs the agent gets: the ``make_env`` handed to ``fit`` wraps each
env it builds in a :class:`TrialCounter`. Each counted trial appends one byte to a counter file,
so trials run in child processes count too (the factory is picklable, e.g. for SB3's subprocess
vector envs); the harness reads the file's size. The protocol allows real trials only through
``make_env``: an env the agent makes itself with ``gym.make`` is outside the harness's count.
"""
from __future__ import annotations

import dataclasses
import importlib
import multiprocessing
import os
import sys
import time
import traceback
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Any

import gymnasium as gym

from phyplan_agents.eval.configuration import agent_config, weights_record
from phyplan_agents.eval.protocol import Agent, check_agent
from phyplan_agents.eval.provenance import is_installed
from phyplan_agents.runtime import setup_runtime

#: An agent factory: a zero-argument callable, or an import string ``"package.module:attribute"``.
EntryPoint = str | Callable[[], Agent]


def load_entry_point(entry_point: EntryPoint) -> Callable[[], Agent]:
    """Resolve ``"package.module:attribute"`` to the attribute (a callable is returned as is)."""
    if callable(entry_point):
        return entry_point
    module_name, _, attribute = entry_point.partition(":")
    if not module_name or not attribute:
        raise ValueError(f"entry point {entry_point!r} is not of the form 'package.module:attribute'")
    return getattr(importlib.import_module(module_name), attribute)


# --- counting real trials --------------------------------------------------------------------------
class TrialCounter(gym.Wrapper):
    """Appends one byte to the file at ``counter_path`` for every trial (``step``) the env runs.

    :param env: the env whose trials are counted.
    :param counter_path: the counter file, shared by every env of one agent (and its child processes).
    """

    def __init__(self, env: gym.Env, counter_path: str):
        super().__init__(env)
        self.counter_path = counter_path

    def step(self, action):
        result = self.env.step(action)  # count trials that ran, not rejected actions
        with open(self.counter_path, "ab") as counter:
            counter.write(b".")
        return result


def count_real_trials(path: str) -> int:
    """Real trials counted so far in the counter file at ``path``."""
    return os.path.getsize(path)


@dataclasses.dataclass(frozen=True)
class CountedEnvFactory:
    """The ``make_env`` handed to ``fit``: ``gym.make(env_id, **kwargs)`` in a :class:`TrialCounter`.

    It is picklable, so an agent may pass it to subprocess vector envs; their trials are counted too.
    Its envs are of the unit's ``setting`` (an attribute agents may read, e.g. to key a model cache):
    real trials are real in the world the agent is evaluated in, so the agent cannot choose the
    setting or its parts.
    """

    env_id: str
    counter_path: str
    setting: str = "ideal"

    def __call__(self, **kwargs: Any) -> gym.Env:
        fixed = sorted(set(kwargs) & {"setting", "perception", "actuation_noise", "physics_variation"})
        if fixed:
            raise ValueError(f"make_env: {fixed} are fixed by the evaluation (setting {self.setting!r})")
        return TrialCounter(gym.make(self.env_id, setting=self.setting, **kwargs), self.counter_path)


# --- the agent's process ---------------------------------------------------------------------------
class AgentFailure(Exception):
    """The agent raised, hung past its deadline, or its process died."""


@dataclasses.dataclass(frozen=True)
class CallResult:
    """What one call into the agent returned, how long it took and what it cost."""

    value: Any
    wall_s: float  # measured inside the agent's process: pure agent time, no pipe overhead
    proxy_calls: int  # proxy-simulator calls the agent reported making during the call
    real_trials: int  # real trials the agent ran during the call
    cpu_s: float  # CPU time of the agent's process (all its threads, not its children) during the call


#: The thread-count variables of the native thread pools agents use (OpenMP, OpenBLAS, MKL).
_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def _one_thread_per_pool() -> None:
    """One thread in each native thread pool of the agent's process: a sweep runs one unit per core
    (``--workers``), so more threads would only contend for the same cores. Libraries loaded later
    read the variables when they load; those loaded already (numpy's OpenBLAS, which the fork server
    imported) are limited through threadpoolctl where it is installed (the agents extra lists it)."""
    os.environ.update(dict.fromkeys(_THREAD_VARIABLES, "1"))
    if is_installed("threadpoolctl"):
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)  # applies at once and stays: nothing restores it


def _serve(connection: Connection, entry_point: EntryPoint, environment: dict[str, str],
           working_directory: str, import_path: list[str]) -> None:
    """The agent process's loop: build the agent, then answer calls until ``close`` or EOF."""
    # A fork server's child inherits the server's state from when it started, not the harness's now.
    os.environ.clear()
    os.environ.update(environment)
    os.chdir(working_directory)
    sys.path[:] = import_path
    setup_runtime(torch_threads=1)  # before the agent imports torch; parallel units share the cores
    _one_thread_per_pool()
    agent: Agent | None = None
    try:
        while True:
            method, args = connection.recv()
            if method == "close":
                return
            start, cpu_start = time.perf_counter(), time.process_time()
            try:
                if method == "build":
                    agent = load_entry_point(entry_point)()
                    reply = ("ok", (check_agent(agent), agent_config(agent), weights_record(agent.weights())))
                else:
                    reply = ("ok", getattr(agent, method)(*args))
            except Exception as error:  # an agent's bug is a result to record, not a crash of the sweep
                reply = ("error", _describe(error))
            wall_s, cpu_s = time.perf_counter() - start, time.process_time() - cpu_start
            proxy_calls = int(getattr(agent, "proxy_calls", 0))
            try:
                connection.send((*reply, wall_s, proxy_calls, cpu_s))
            except Exception as error:  # e.g. an action that cannot be pickled
                connection.send(("error", f"{method}() returned a value that cannot be sent: {_describe(error)}",
                                 wall_s, proxy_calls, cpu_s))
    except (EOFError, KeyboardInterrupt):  # the harness is gone, or Ctrl-C: the harness handles it
        return


def _describe(error: BaseException) -> str:
    frames = traceback.extract_tb(error.__traceback__)
    where = f" (at {frames[-1].filename}:{frames[-1].lineno})" if frames else ""
    return f"{type(error).__name__}: {error}{where}"


def _start_method() -> multiprocessing.context.BaseContext:
    """A fork server where the platform has one, else spawn.

    Not a plain fork: the harness's process may hold threads (torch, Ray, tqdm) that a fork would
    break. A fork server is a clean single-threaded process with the env stack already imported,
    so each agent process starts in milliseconds instead of the second a spawn takes.
    """
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    # Takes effect when this process's server starts. "__main__" lets a script define its agent
    # class itself, as under spawn (the script needs the usual ``if __name__ == "__main__"`` guard).
    context.set_forkserver_preload(["__main__", __name__])
    return context


#: The environment variable that tells an agent process where its unit's own files go (under ``--results``).
OUTPUT_DIR_VARIABLE = "PHYPLAN_AGENT_OUTPUT_DIR"


class AgentProcess:
    """One agent in its own process; :meth:`call` runs one method with a deadline.

    The process sees the harness's environment variables, working directory and ``sys.path`` as
    they are when it starts.

    :param entry_point: builds the agent inside the new process.
    :param counter_path: the file that counts real trials (see :class:`TrialCounter`).
    :param output_dir: where the agent may write files of its own (logs, transcripts); it reads the
        folder from ``$PHYPLAN_AGENT_OUTPUT_DIR`` (:data:`OUTPUT_DIR_VARIABLE`), set only in its process.
    """

    def __init__(self, entry_point: EntryPoint, counter_path: str, output_dir: str | os.PathLike | None = None):
        context = _start_method()
        self._connection, child_end = context.Pipe()
        self._counter_path = counter_path
        self._proxy_calls_reported = 0  # the agent's proxy_calls counter after the previous call
        environment = dict(os.environ)
        if output_dir is not None:
            environment[OUTPUT_DIR_VARIABLE] = os.fspath(output_dir)
        self._process = context.Process(target=_serve, name="phyplan-agent",
                                        args=(child_end, entry_point, environment, os.getcwd(), list(sys.path)))
        self._process.start()
        child_end.close()

    def call(self, method: str, *args: Any, timeout_s: float) -> CallResult:
        """Run ``agent.<method>(*args)``; raise :class:`AgentFailure` if it raises, hangs or dies."""
        trials_before = count_real_trials(self._counter_path)
        try:
            self._connection.send((method, args))
            if not self._connection.poll(timeout_s):
                self.kill()
                raise AgentFailure(f"{method}() did not return within {timeout_s:g} s; the agent process was killed")
            status, value, wall_s, proxy_calls, cpu_s = self._connection.recv()
        except (EOFError, BrokenPipeError, ConnectionResetError):
            self._process.join(timeout=5)
            raise AgentFailure(f"the agent process died during {method}() "
                               f"(exit code {self._process.exitcode})") from None
        new_proxy_calls = proxy_calls - self._proxy_calls_reported
        self._proxy_calls_reported = proxy_calls
        if status == "error":
            raise AgentFailure(f"{method}() raised {value}")
        return CallResult(value, wall_s, new_proxy_calls, count_real_trials(self._counter_path) - trials_before, cpu_s)

    def is_alive(self) -> bool:
        return self._process.is_alive()

    def kill(self) -> None:
        if self._process.is_alive():
            self._process.kill()
        self._process.join()

    def close(self) -> None:
        """Ask the agent's process to exit; kill it if it does not within a few seconds."""
        if self._process.is_alive():
            try:
                self._connection.send(("close", ()))
            except (BrokenPipeError, OSError):
                pass  # already gone
            self._process.join(timeout=5)
        self.kill()
        self._connection.close()

    def __enter__(self) -> AgentProcess:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()
