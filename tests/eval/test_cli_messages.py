"""What phyplan-eval says (issue 19): progress in a log, one line instead of a traceback for bad files
and a missing Ray, Ctrl-C and resuming. (What the leaderboard says: ``tests/leaderboard``.)"""
import pytest

from phyplan_agents import run_unit
from phyplan_agents.eval import evaluate, executors, harness, results
from tests.eval.helpers import TINY, random_unit, truncate


@pytest.mark.parametrize("workers", ["1", "2"])
def test_a_log_gets_one_line_per_finished_unit_in_process_or_from_a_pool(workers, tmp_path, capsys):
    command = [*TINY, "--tasks", "Launch", "Bounce", "--workers", workers, "--results", str(tmp_path)]
    assert evaluate.main(command) == 0
    lines = capsys.readouterr().out.splitlines()  # captured: not a terminal
    first, second = lines[:2]  # a pool finishes its units in any order
    assert first.startswith("[1/2 units, about ") and " left] random/" in first
    assert second.startswith("[2/2 units, all done] random/")
    assert {line.split("] ")[1].split("/")[1] for line in (first, second)} == {"Launch", "Bounce"}
    assert all(line.endswith(" s") and "(ideal setting): regret " in line and "after 1 trials, 0/1 contexts failed"
               in line for line in (first, second))
    # A rerun keeps the finished units and says so.
    assert evaluate.main(command) == 0
    assert capsys.readouterr().out.splitlines()[0] == "2 of 2 units are finished already and kept (--force redoes them)"


def test_a_truncated_result_file_is_named_in_one_line(tmp_path, capsys):
    unit = random_unit(tmp_path)
    run_unit(unit)
    truncate(unit.path)
    assert evaluate.main([*TINY, "--results", str(tmp_path)]) == 1
    captured = capsys.readouterr()
    assert f"{unit.path} is not valid JSON" in captured.err and "delete it or use --force" in captured.err
    assert "Traceback" not in captured.err and "regret after" not in captured.out
    assert evaluate.main([*TINY, "--results", str(tmp_path), "--force"]) == 0


def test_a_truncated_context_file_is_named_in_one_line(tmp_path, capsys):
    unit = random_unit(tmp_path)
    results.write_json_atomic(results.partial_dir(unit.path) / "header.json", unit.header())
    broken = results.context_file(unit.path, 0)
    broken.write_text('{"index": 0, "goal": [0.1')
    assert evaluate.main([*TINY, "--results", str(tmp_path)]) == 1
    error = capsys.readouterr().err
    assert f"CorruptResultFile: {broken} is not valid JSON" in error and "delete it or use --force" in error


def test_the_ray_executor_without_ray_is_a_usage_error(monkeypatch, capsys):
    monkeypatch.setattr(executors, "is_installed", lambda module: module != "ray")
    with pytest.raises(SystemExit) as exit_info:
        evaluate.main([*TINY, "--executor", "ray"])
    assert exit_info.value.code == 2
    assert "--executor ray needs Ray, which is not installed: pip install 'phyplan[ray]'" in capsys.readouterr().err


def test_ctrl_c_exits_130_keeping_finished_contexts_and_a_rerun_says_what_it_resumes(tmp_path, monkeypatch, capsys):
    play = harness._play_context

    def interrupted_in_the_second_context(session, env, unit, index):
        if index == 1:
            raise KeyboardInterrupt
        return play(session, env, unit, index)

    monkeypatch.setattr(harness, "_play_context", interrupted_in_the_second_context)
    command = [*TINY, "--contexts", "2", "--results", str(tmp_path)]
    with pytest.raises(SystemExit) as exit_info:
        evaluate.main(command)
    assert exit_info.value.code == 130
    assert ("interrupted: every finished unit and context is kept; rerun the same command to resume"
            in capsys.readouterr().err)
    monkeypatch.setattr(harness, "_play_context", play)
    assert evaluate.main(command) == 0
    assert "resuming random/Launch/seed0 (ideal setting): 1/2 contexts done" in capsys.readouterr().out.splitlines()


def test_a_refused_trial_budget_prints_no_figure_of_the_stored_one(tmp_path, capsys):
    run_unit(random_unit(tmp_path, trials=2))
    assert evaluate.main([*TINY, "--results", str(tmp_path)]) == 1  # --trials 1 on a 2-trial unit
    captured = capsys.readouterr()
    assert "regret after" not in captured.out
    assert "trials: stored 2, requested 1" in captured.err and "--force" in captured.err
