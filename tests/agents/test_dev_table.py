"""benchmarks/robust_dev_table.py: the paired comparison of one agent's results from two folders."""
from types import SimpleNamespace

from benchmarks.robust_dev_table import versus_other


def _row(regrets: dict[str, dict[int, float]]):
    return SimpleNamespace(cells={task: SimpleNamespace(regret_by_context=by_context, has_results=bool(by_context))
                                  for task, by_context in regrets.items()})


def test_versus_other_pairs_an_agent_with_itself_in_another_folder(capsys):
    this = {"a": _row({"Bounce": {0: 0.1, 1: 0.2, 2: 0.0}, "Slide": {0: 0.3}})}
    other = {"a": _row({"Bounce": {0: 0.2, 1: 0.4, 2: 0.3}, "Slide": {}})}
    versus_other(this, other, ["Bounce", "Slide"])
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0] == "| A (this) - A (other) | Bounce |"  # Slide: no results in the other folder
    mean = (-0.1 - 0.2 - 0.3) / 3
    assert lines[2].startswith(f"| a | {mean:+.3f} ± 0.058 (p< ") and "p> " in lines[2]
