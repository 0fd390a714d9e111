"""What the harness hands the agent and records: the commanded action (never the executed one) to
``observe``, both in the result file, the agent's diagnostics, the software versions; real trials are
counted by a wrapper, with no patching of the env class."""
import pytest

from phyplan_agents import Agent, AgentCapabilities, ConstructionControls, UnitSpec, run_unit
from phyplan_agents.eval import results
from phyplan_agents.eval.agent_process import CountedEnvFactory, TrialCounter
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
