"""What the harness hands the agent and records: the commanded action (never the executed one) to
``observe``, both in the result file, the agent's diagnostics, the software versions; real trials are
counted by a wrapper, with no patching of the env class; CPU time is recorded, and the agent's
process is single-threaded."""
import subprocess
import time

import pytest

from phyplan_agents import Agent, AgentCapabilities, ConstructionControls, UnitSpec, run_unit
from phyplan_agents.eval import provenance, results
from phyplan_agents.eval.agent_process import CountedEnvFactory, TrialCounter
from phyplan_agents.eval.provenance import is_installed
from phyplan_envs.env import PhyPlanEnv


class OverTheTop(Agent):
    """Asks for every used control far above its bound; its diagnostics say what observe() was told."""

    capabilities = AgentCapabilities(chooses_tools=False)

    def reset(self, task, obs, seed):
        self.controls = ConstructionControls(task)
        self.observed: list[float] = []

    def act(self, obs):
        return self.controls.action(self.controls.high + 100.0)

    def observe(self, action, reward, outcome_xy, obs):
        self.observed.append(float(action["controls"][self.controls.indices[0]]))

    def diagnostics(self):
        return {"fallbacks": len(self.observed), "first_observed_control": self.observed[0], "transcript": None}


class BadDiagnostics(OverTheTop):
    def diagnostics(self):
        return {"fallbacks": float("nan"), "transcript": ["not", "a", "figure"]}


def unit(tmp_path, entry_point, **options) -> UnitSpec:
    return UnitSpec(agent=entry_point.__name__, entry_point=entry_point, task="Launch", contexts=1, trials=2,
                    results_root=str(tmp_path), **options)


def test_observe_gets_the_commanded_action_and_the_file_records_both(tmp_path):
    data = results.read_json(run_unit(unit(tmp_path, OverTheTop)))
    (context,) = data["contexts"]
    assert context["status"] == "ok"
    first = context["trials"][0]
    name = next(iter(first["clipped"]))
    assert first["clipped"][name][0] > first["clipped"][name][1]  # given above the bound, used at it
    assert len(first["executed_controls"]) == len(first["controls"])
    assert context["diagnostics"]["fallbacks"] == 2  # one observe() per trial
    high = ConstructionControls(PhyPlanEnv("Launch").description).high[0]
    assert context["diagnostics"]["first_observed_control"] == pytest.approx(high)  # clipped, as commanded


def test_result_files_record_the_software_that_made_them(tmp_path):
    software = results.read_json(run_unit(unit(tmp_path, OverTheTop)))["run"]["software"]
    assert set(software) == {"phyplan", "git_commit", "python", "mujoco", "gymnasium", "torch"}
    assert software["phyplan"] and software["mujoco"] and software["python"].count(".") == 2


def test_broken_diagnostics_fail_the_context(tmp_path):
    (context,) = results.read_json(run_unit(unit(tmp_path, BadDiagnostics)))["contexts"]
    assert context["status"] == "failed" and "diagnostics()['fallbacks'] must be a finite number" in context["error"]


def test_trials_are_counted_by_a_wrapper_not_by_patching_the_env(tmp_path):
    original_step = PhyPlanEnv.step
    counter = tmp_path / "counter"
    counter.touch()
    env = CountedEnvFactory("phyplan/Launch-v0", str(counter))(max_trials=2)
    assert isinstance(env, TrialCounter) and PhyPlanEnv.step is original_step
    env.reset(seed=0)
    env.step(env.action_space.sample())
    assert counter.stat().st_size == 1


class BusyAgent(OverTheTop):
    """Spends CPU in every ``act`` and reports the threads of its process's native thread pools."""

    def act(self, obs):
        deadline = time.process_time() + 0.05
        while time.process_time() < deadline:
            pass
        return super().act(obs)

    def diagnostics(self):
        import torch
        from threadpoolctl import threadpool_info

        return {"torch_threads": torch.get_num_threads(),
                "most_native_threads": max(pool["num_threads"] for pool in threadpool_info())}


def test_cpu_time_is_recorded_per_context_and_files_without_it_still_read(tmp_path):
    data = results.read_json(run_unit(unit(tmp_path, BusyAgent)))
    (context,) = data["contexts"]
    assert context["agent_cpu_s"] >= 2 * 0.05  # two trials, each act spending 50 ms of CPU
    assert context["harness_cpu_s"] > 0  # the env's trials
    assert results.unit_cpu_s(data) == pytest.approx(context["agent_cpu_s"] + context["harness_cpu_s"])
    assert results.unit_wall_s(data) >= 0
    older = {**data, "contexts": [{k: v for k, v in context.items() if not k.endswith("cpu_s")}], "run": {}}
    assert results.unit_cpu_s(older) is None and results.unit_wall_s(older) is None


@pytest.mark.skipif(not is_installed("threadpoolctl") or not is_installed("torch"), reason="needs threadpoolctl, torch")
def test_an_agent_runs_single_threaded_in_its_process(tmp_path):
    (context,) = results.read_json(run_unit(unit(tmp_path, BusyAgent)))["contexts"]
    assert context["diagnostics"] == {"torch_threads": 1, "most_native_threads": 1}


def test_an_untracked_file_makes_the_commit_dirty(tmp_path):
    def git(*args):
        subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=tmp_path, check=True,
                       capture_output=True)

    git("init", "-q")
    (tmp_path / ".gitignore").write_text("ignored/\n")
    git("add", ".gitignore")
    git("commit", "-q", "-m", "first")
    clean = provenance.git_commit(tmp_path)
    assert clean and not clean.endswith("+dirty")
    (tmp_path / "ignored").mkdir()
    (tmp_path / "ignored" / "cache.json").write_text("{}")
    provenance.git_commit.cache_clear()
    assert provenance.git_commit(tmp_path) == clean  # what git ignores does not run
    (tmp_path / "leaderboard_results" / "realistic" / "test").mkdir(parents=True)
    (tmp_path / "leaderboard_results" / "realistic" / "test" / "unit.json").write_text("{}")
    provenance.git_commit.cache_clear()
    assert provenance.git_commit(tmp_path) == clean  # a finished unit of a long run changes nothing that runs
    (tmp_path / "leaderboard_results" / "freeze.json").write_text("{}")  # the test seed the paper preset reads
    provenance.git_commit.cache_clear()
    assert provenance.git_commit(tmp_path) == clean + "+dirty"
    (tmp_path / "leaderboard_results" / "freeze.json").unlink()
    (tmp_path / "new_module.py").write_text("x = 1\n")
    provenance.git_commit.cache_clear()
    assert provenance.git_commit(tmp_path) == clean + "+dirty"
    provenance.git_commit.cache_clear()


def test_the_result_files_pattern_is_the_committed_results_folder():
    from phyplan_agents.leaderboard.presets import COMMITTED_ROOT

    assert provenance.RESULT_FILES == f":(exclude,glob){COMMITTED_ROOT.as_posix()}/*/**"


def test_the_code_identity_tells_apart_two_edits_of_one_commit(tmp_path):
    subprocess.run(["git", "init", "-q"], cwd=tmp_path, check=True)
    (tmp_path / "module.py").write_text("x = 1\n")
    subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "--allow-empty", "-m", "0"],
                   cwd=tmp_path, check=True)

    def identity():
        provenance.git_commit.cache_clear()
        provenance.code_identity.cache_clear()
        return provenance.code_identity(tmp_path)

    first = identity()
    assert "+dirty:" in first and first == identity()  # the same edit: the same identity
    (tmp_path / "module.py").write_text("x = 2\n")
    assert identity() != first
    provenance.git_commit.cache_clear()
    provenance.code_identity.cache_clear()
