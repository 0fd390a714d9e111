"""Smoke tests of examples/train_sb3.py (CleanRL style: the script's main at a tiny budget)."""
import importlib.util
import sys
import warnings
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "examples" / "train_sb3.py"
_spec = importlib.util.spec_from_file_location("train_sb3", SCRIPT)
train_sb3 = sys.modules["train_sb3"] = importlib.util.module_from_spec(_spec)  # dataclasses look it up there
_spec.loader.exec_module(train_sb3)

TINY = ["--task", "Launch", "--total-timesteps", "24", "--eval-every", "12", "--eval-episodes", "1",
        "--max-trials", "2", "--discrete-actions", "50"]


@pytest.mark.parametrize("algo", list(train_sb3.ALGORITHMS))
def test_every_algorithm_trains_and_is_evaluated(algo, capsys):
    evaluation = train_sb3.main(["--algo", algo, *TINY])
    assert evaluation.episodes == 1 and 0.0 <= evaluation.success_rate <= 1.0
    lines = capsys.readouterr().out.splitlines()
    evaluations = [line for line in lines if line.startswith("timesteps")]
    assert len(evaluations) >= 2, lines  # every --eval-every timesteps, and the final policy
    assert any(line.startswith("trained") for line in lines)


@pytest.mark.parametrize("algo, actions", [("sac", "Box(-1.0, 1.0, (5,), float32)"), ("dqn", "Discrete(50)")])
def test_hybrid_views_act_on_tools_too(algo, actions, capsys):
    train_sb3.main(["--algo", algo, "--hybrid", *TINY])
    assert f"actions {actions}" in capsys.readouterr().out  # Launch: one slot (tool entry + 4 controls)


def test_a_saved_model_loads_and_evaluates_the_same(tmp_path, capsys):
    path = tmp_path / "ppo_launch.zip"
    trained = train_sb3.main(["--algo", "ppo", *TINY, "--save", str(path)])
    assert path.exists()
    assert train_sb3.main(["--algo", "ppo", *TINY[:2], "--max-trials", "2", "--eval-episodes", "1",
                           "--load", str(path)]) == trained  # deterministic policy, the same contexts
    with pytest.raises(SystemExit):
        train_sb3.main(["--algo", "ppo", "--hybrid", "--eval-episodes", "1", "--load", str(path)])
    assert "pass the --algo, --task and view options it was trained with" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        train_sb3.main(["--algo", "dqn", "--load", str(path)])
    assert f"--load {path} holds a model trained with --algo ppo or --algo a2c, not --algo dqn" in \
        capsys.readouterr().err
    assert train_sb3.main(["--algo", "a2c", *TINY[:2], "--max-trials", "2", "--eval-episodes", "1",
                           "--load", str(path)]).episodes == 1  # A2C's policy class is PPO's: it loads


def test_a_missing_model_file_is_named_as_given(tmp_path, capsys):
    missing = tmp_path / "nope.zip"
    with pytest.raises(SystemExit):
        train_sb3.main(["--load", str(missing)])
    error = capsys.readouterr().err
    assert f"--load {missing}: no such file" in error and "nope.zip.zip" not in error


def test_the_box_views_warn_of_no_lost_precision():
    args = train_sb3.parse_args(train_sb3.build_parser(), ["--algo", "ppo", *TINY])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # gymnasium warns when float64 bounds are cast to a float32 Box
        train_sb3.make_env(args).close()


@pytest.mark.parametrize("argv, message", [(["--task", "Nope"], "unknown task 'Nope'"),
                                           (["--total-timesteps", "0"], "must be a positive integer, got 0"),
                                           (["--algo", "ddpg"], "invalid choice: 'ddpg'"),
                                           (["--load", "a.zip", "--save", "b.zip"], "--save has nothing to save")])
def test_bad_options_are_usage_errors(argv, message, capsys):
    with pytest.raises(SystemExit):
        train_sb3.main(argv)
    assert message in capsys.readouterr().err


def test_task_ids_are_accepted_as_well_as_names():
    assert train_sb3.env_id_of("Bridge") == train_sb3.env_id_of("phyplan/Bridge-v0") == "phyplan/Bridge-v0"
