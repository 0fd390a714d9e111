"""docs/rl_libraries.md: every code block of the page runs here, at a tiny budget.

The blocks are read out of the page by their ``<!-- snippet: NAME -->`` markers, so the page and
these tests cannot drift apart; RL Zoo's command is run as the page writes it, in a subprocess.
"""
from __future__ import annotations

import csv
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from stable_baselines3 import PPO
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.policies import MultiInputActorCriticPolicy

import phyplan_envs
from phyplan_envs.wrappers import HybridBox

REPO = Path(__file__).resolve().parents[2]
DOC = REPO / "docs" / "rl_libraries.md"
TEXT = DOC.read_text()
LAUNCH = "phyplan/Launch-v0"
TESTED = {"sb3", "sb3-dict", "solved", "monitor-csv", "rl-zoo", "cleanrl-make-env", "cleanrl-stats"}


def snippet(name: str) -> str:
    """The code of the fenced block right after ``<!-- snippet: name -->``."""
    match = re.search(rf"<!-- snippet: {re.escape(name)} -->\n```\w+\n(.*?)\n```", TEXT, re.DOTALL)
    assert match, f"no snippet {name!r} in {DOC.name}"
    return match.group(1)


def run_snippet(name: str, namespace: dict | None = None, replace: tuple[str, str] | None = None) -> dict:
    code = snippet(name)
    if replace is not None:
        assert code.count(replace[0]) == 1, f"snippet {name!r} should hold {replace[0]!r} once"
        code = code.replace(*replace)
    namespace = {"__name__": f"snippet_{name}"} if namespace is None else namespace
    exec(compile(code, f"{DOC.name}:{name}", "exec"), namespace)
    return namespace


@pytest.fixture(scope="module")
def actions():
    """(hit, miss, goal): Box actions of the HybridBox view of Launch. ``hit`` lands on ``goal``
    (a trial there succeeds: the simulation is deterministic), ``miss`` leaves the ball at its start
    (R = 0 whatever the goal)."""
    env = HybridBox(gym.make(LAUNCH))
    rng = np.random.default_rng(0)
    found = {}
    while not {"hit", "miss"} <= set(found):
        action = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        env.reset(options={"goal": (1.0, 1.0)})  # far from anything the ball reaches
        _, reward, *_, info = env.step(action)
        if reward == 0.0 and "miss" not in found:
            found["miss"] = action
        elif reward != 0.0 and "hit" not in found:
            found["hit"], found["goal"] = action, info["outcome"].copy()
    env.close()
    return found["hit"], found["miss"], found["goal"]


def test_the_spec_gives_max_trials_as_the_episode_length_without_a_time_limit():
    env = gym.make(LAUNCH, max_trials=3)
    assert env.spec.max_episode_steps == 3
    assert not any("TimeLimit" in type(wrapper).__name__ for wrapper in _wrappers(env))
    env.close()


def _wrappers(env: gym.Env) -> list[gym.Env]:
    chain = [env]
    while isinstance(chain[-1], gym.Wrapper):
        chain.append(chain[-1].env)
    return chain


def test_every_snippet_of_the_page_is_tested_and_every_link_resolves():
    assert set(re.findall(r"<!-- snippet: ([\w-]+) -->", TEXT)) == TESTED
    for link in re.findall(r"\]\(([^)#]+)\)", TEXT):
        assert (DOC.parent / link).exists(), link
    for path in ("examples/train_sb3.py", "baselines/ppo_agent.py"):
        assert path in TEXT and (REPO / path).exists(), path


# --- spaces ---------------------------------------------------------------------------------------
def test_mlp_policy_fails_on_the_dict_action_then_on_the_dict_observation():
    with pytest.raises(AssertionError) as action_error:
        PPO("MlpPolicy", gym.make(LAUNCH))
    message = str(action_error.value)
    assert message.startswith("The algorithm only supports (<class 'gymnasium.spaces.box.Box'>")
    assert "as action spaces but Dict('controls': Box(" in message
    assert "AssertionError: The algorithm only supports (<class 'gymnasium.spaces.box.Box'>" in TEXT
    with pytest.raises(ValueError) as observation_error:
        PPO("MlpPolicy", HybridBox(gym.make(LAUNCH)))
    assert f"ValueError: {observation_error.value}\n" in TEXT  # the page quotes it whole


# --- stable-baselines3 ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def sb3():
    """The page's SB3 recipe, run for one rollout (100 trials) instead of 1000."""
    return run_snippet("sb3", replace=("budget = 1000", "budget = 16"))


def test_sb3_recipe_trains_on_box_views_and_keeps_regret_and_success(sb3, capsys):
    model = sb3["model"]
    assert model.num_timesteps == 100  # one rollout of n_steps: each one a real trial
    assert model.action_space == gym.spaces.Box(-1.0, 1.0, (5,), np.float32)  # Launch: 1 tool entry + 4 controls
    assert model.observation_space.shape == (9,)
    assert len(sb3["episodes"]) >= 100 // 5  # episodes of at most max_trials = 5 trials
    for episode in sb3["episodes"]:
        assert set(episode) == {"r", "l", "t", "regret", "success"}
        assert 1 <= episode["l"] <= 5
        if episode["l"] < 5:  # an episode ends before its budget only at a success
            assert episode["success"]


def test_sb3_multi_input_policy_keeps_the_dict_observation(sb3):
    namespace = run_snippet("sb3-dict", dict(sb3), replace=("n_steps=100, batch_size=50", "n_steps=8, batch_size=8"))
    model = namespace["model"]
    assert isinstance(model.policy, MultiInputActorCriticPolicy)
    assert isinstance(model.observation_space, gym.spaces.Dict)
    model.learn(total_timesteps=8)
    assert model.num_timesteps == 8


def test_monitor_records_the_last_steps_regret_and_success_in_its_csv(sb3, actions, tmp_path, monkeypatch):
    hit, miss, goal = actions
    monkeypatch.chdir(tmp_path)
    (tmp_path / "runs").mkdir()
    env = sb3["make_env"](monitor_file="runs/launch", max_trials=2)
    played = []
    for plan in ([miss, hit], [miss, miss], [hit]):
        env.reset(options={"goal": goal})
        for action in plan:
            *_, terminated, truncated, info = env.step(action)
        assert terminated or truncated
        played.append((info["regret"], info["success"]))
    assert played == [(0.0, True), (1.0, False), (0.0, True)]  # hit: R = 1, regret 0
    returns = env.get_wrapper_attr("get_episode_rewards")()
    env.close()
    namespace = run_snippet("monitor-csv")
    assert namespace["regrets"] == [0.0, 1.0, 0.0]
    assert namespace["solved"] == [True, False, True]
    assert [float(row["r"]) for row in namespace["rows"]] == returns == [1.0, 0.0, 1.0]
    assert [int(row["l"]) for row in namespace["rows"]] == [2, 2, 1]


def test_without_terminate_on_success_the_solved_flag_differs_from_the_last_success(sb3, actions):
    hit, miss, goal = actions
    namespace = run_snippet("solved", {"gym": gym, "Monitor": Monitor})
    env = namespace["env"]
    to_dict = HybridBox(gym.make(LAUNCH)).action  # the snippet's env takes the Dict action
    env.reset(options={"goal": goal})
    for trial, action in enumerate([hit, miss, miss, miss, miss], start=1):
        *_, terminated, truncated, info = env.step(to_dict(action))
        assert info["solved"] and not terminated and truncated == (trial == 5)
        assert info["first_success_trial"] == 1  # the env's own record says the same
    assert not info["success"]  # what Monitor(info_keywords=("success",)) would record
    assert info["episode"]["solved"] is True and info["episode"]["regret"] == 0.0
    env.reset()  # a new context starts unsolved
    *_, info = env.step(to_dict(miss))
    assert not info["solved"] and info["first_success_trial"] == 0


# --- RL Zoo ---------------------------------------------------------------------------------------
def zoo_command() -> list[str]:
    argv = shlex.split(snippet("rl-zoo").replace("\\\n", " "))
    assert argv[:3] == ["python", "-m", "rl_zoo3.train"]
    return argv


def test_rl_zoo_file_has_every_task_and_a_tuple_of_monitor_keywords():
    argv = zoo_command()
    config = REPO / argv[argv.index("-conf") + 1]
    entries = yaml.safe_load(config.read_text())
    assert sorted(entries) == sorted(phyplan_envs.ENV_ID_OF[name] for name in phyplan_envs.TASK_NAMES)  # no held-out
    for entry in entries.values():
        assert eval(entry["monitor_kwargs"]) == {"info_keywords": ("regret", "success")}  # RL Zoo evals it
        assert entry["env_wrapper"] == ["phyplan_envs.wrappers.HybridBox", "gymnasium.wrappers.FlattenObservation"]


def test_monitor_refuses_a_list_of_info_keywords(tmp_path):
    with pytest.raises(TypeError, match=re.escape('can only concatenate tuple (not "list") to tuple')):
        Monitor(gym.make(LAUNCH), filename=str(tmp_path / "m"), info_keywords=["regret", "success"])


def run_zoo(arguments: list[str]) -> subprocess.CompletedProcess:
    """``python -m rl_zoo3.train ARGUMENTS`` from the repository root. In a subprocess: importing
    rl_zoo3 patches Gymnasium (its own ``TimeLimit``) for the whole process."""
    environ = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    return subprocess.run([sys.executable, "-m", "rl_zoo3.train", *arguments], cwd=REPO, env=environ,
                          capture_output=True, text=True, timeout=300)


def test_rl_zoo_refuses_the_module_colon_id_form(tmp_path):
    done = run_zoo(["--algo", "ppo", "--env", "phyplan_envs:phyplan/Launch-v0", "--gym-packages", "phyplan_envs",
                    "-f", str(tmp_path)])
    assert done.returncode != 0
    assert "ValueError: phyplan_envs:phyplan/Launch-v0 not found in gym registry" in done.stderr
    assert not any(tmp_path.iterdir())  # refused before anything was made


def test_rl_zoo_command_of_the_page_trains_and_saves_a_model(tmp_path):
    tiny = ["-n", "16", "-f", str(tmp_path), "--eval-freq", "-1", "--seed", "0", "--num-threads", "1",
            "-params", "n_steps:16", "batch_size:16", "--env-kwargs", "max_trials:2"]
    done = run_zoo([*zoo_command()[3:], *tiny])
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    run = tmp_path / "ppo" / "phyplan-Launch-v0_1"
    assert (run / "phyplan-Launch-v0" / "vecnormalize.pkl").exists()
    model = PPO.load(run / "phyplan-Launch-v0.zip")
    assert model.action_space.shape == (5,) and model.observation_space.shape == (9,)
    with open(run / "0.monitor.csv") as file:
        assert file.readline().startswith("#")
        rows = list(csv.DictReader(file))
    assert rows and set(rows[0]) == {"r", "l", "t", "regret", "success"}
    assert all(1 <= int(row["l"]) <= 2 for row in rows)  # --env-kwargs reached the env
    for row in rows:
        assert float(row["regret"]) >= 0.0 and row["success"] in ("True", "False")
        if int(row["l"]) == 1:  # ended before its budget: only at a success
            assert row["success"] == "True"


# --- CleanRL --------------------------------------------------------------------------------------
def step_stats(namespace: dict, action: np.ndarray) -> dict:
    namespace.pop("returns", None)
    namespace["action"] = action
    return run_snippet("cleanrl-stats", namespace)


def test_cleanrl_vector_env_reports_episodes_under_final_info():
    namespace = run_snippet("cleanrl-make-env")
    envs = namespace["envs"]
    assert envs.num_envs == 2
    assert envs.single_action_space == gym.spaces.Box(-1.0, 1.0, (5,), np.float32)
    assert envs.single_observation_space.shape == (9,)
    envs.reset(seed=0)
    envs.action_space.seed(0)
    rewards = [[], []]
    for _ in range(10):
        step_stats(namespace, envs.action_space.sample())
        for i in range(2):
            rewards[i].append(namespace["reward"][i])
        if "returns" in namespace:
            break
    assert "returns" in namespace, "no episode ended in 10 trials of 5-trial episodes"
    ended = np.flatnonzero(namespace["ended"])
    assert ended.size >= 1
    np.testing.assert_allclose(namespace["returns"], [sum(rewards[i]) for i in ended])
    np.testing.assert_allclose(namespace["regrets"], [1.0 - max(rewards[i]) for i in ended])
    assert namespace["successes"].dtype == bool
    envs.close()


def test_cleanrl_stats_when_one_sub_env_solves_its_context_and_the_other_does_not(actions):
    """Both sub-envs end on the same step, one with a success and one without. Gymnasium batches each
    info key into an array typed by the first sub-env's value, so this needs the env's info values to
    keep one type on every step (``first_success_trial`` was None before a success: TypeError here)."""
    hit, miss, goal = actions
    make_env = run_snippet("cleanrl-make-env")["make_env"]
    envs = gym.vector.SyncVectorEnv([make_env(LAUNCH, max_trials=1) for _ in range(2)],
                                    autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
    envs.reset(seed=0, options={"goal": goal})
    namespace = step_stats({"envs": envs}, np.stack([hit, miss]))
    assert list(namespace["ended"]) == [True, True]
    assert list(namespace["successes"]) == [True, False]
    assert list(namespace["regrets"]) == [0.0, 1.0]
    assert list(namespace["returns"]) == [1.0, 0.0]
    envs.close()


def test_next_step_autoreset_spends_a_step_on_no_trial(actions):
    hit, miss, _ = actions
    make_env = run_snippet("cleanrl-make-env")["make_env"]
    envs = gym.vector.SyncVectorEnv([make_env(LAUNCH, max_trials=1)])  # Gymnasium's default: NEXT_STEP
    assert envs.autoreset_mode == gym.vector.AutoresetMode.NEXT_STEP
    envs.reset(seed=0)
    _, reward, terminated, truncated, infos = envs.step(hit[None])
    assert truncated[0] and "final_info" not in infos and infos["_episode"][0]
    assert infos["episode"]["r"][0] == reward[0] != 0.0 and infos["regret"][0] == 1.0 - reward[0]
    _, reward, terminated, truncated, infos = envs.step(hit[None])  # the reset: the action is ignored
    assert reward[0] == 0.0 and not terminated[0] and not truncated[0]
    assert "trial" not in infos and set(infos) == {"goal", "_goal"}  # reset's info: no trial ran
    envs.close()
