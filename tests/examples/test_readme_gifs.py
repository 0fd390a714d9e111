"""The README's GIFs come from a script: it must still find a landing trial and write a real GIF."""
import importlib.util
from pathlib import Path

import pytest

imageio = pytest.importorskip("imageio.v2")
SCRIPT = Path(__file__).resolve().parents[2] / "examples" / "readme_gifs.py"


def test_bounce_gif_shows_a_landing_trial(tmp_path):
    spec = importlib.util.spec_from_file_location("readme_gifs", SCRIPT)
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    assert script.main(["--tasks", "Bounce", "--contexts", "1", "--width", "96", "--height", "72",
                        "--out-dir", str(tmp_path)]) == 0
    frames = imageio.mimread(tmp_path / "bounce.gif")
    assert len(frames) > 3 and frames[0].shape[:2] == (72, 96)
    assert any((a != b).any() for a, b in zip(frames, frames[1:]))  # the ball moves


def test_a_held_out_task_gets_the_oracles_trial_not_an_agents(tmp_path, monkeypatch):
    spec = importlib.util.spec_from_file_location("readme_gifs", SCRIPT)
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    monkeypatch.setattr(script, "landing_trial", None)  # PhyPlan's path: calling it would fail the test
    assert script.main(["--tasks", "Cascade", "--contexts", "2", "--oracle-pool", "64", "--width", "96",
                        "--height", "72", "--out-dir", str(tmp_path)]) == 0  # record_gif raises unless it lands
    frames = imageio.mimread(tmp_path / "cascade.gif")
    assert len(frames) > 3 and frames[0].shape[:2] == (72, 96)
