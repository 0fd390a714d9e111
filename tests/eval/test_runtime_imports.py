"""No import side effects: importing a package changes no environment variable, no ``sys.modules``
entry and no thread count; rendering picks EGL itself on headless Linux; ``setup_runtime`` is the
one explicit place for process settings."""
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from phyplan_envs import rendering

REPO = Path(__file__).resolve().parents[2]


def run_python(code: str, environment: dict[str, str] | None = None) -> str:
    """Run ``code`` in a fresh interpreter on this checkout; return its stdout (fail on a non-zero exit)."""
    env = {key: value for key, value in os.environ.items() if key not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY",
                                                                         "WAYLAND_DISPLAY", "OMP_NUM_THREADS")}
    env.update(environment or {}, PYTHONPATH=str(REPO))
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=env, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    return done.stdout


@pytest.mark.parametrize("platform", ["darwin", "win32", "linux"])
def test_importing_phyplan_envs_leaves_the_environment_alone(platform):
    out = run_python(f"""
        import os, sys
        import gymnasium, mujoco, dm_control.mjcf  # what they do at import is theirs, not ours
        sys.platform = {platform!r}  # MuJoCo accepts only glfw/cgl/wgl outside Linux: no egl may appear
        before = dict(os.environ)
        import phyplan_envs
        assert "MUJOCO_GL" not in os.environ, os.environ["MUJOCO_GL"]
        assert dict(os.environ) == before, set(os.environ.items()) ^ set(before.items())
        gymnasium.make("phyplan/Launch-v0").reset(seed=0)
        print("ok")
    """)
    assert out.strip() == "ok"


def test_importing_the_agent_packages_changes_no_process_state():
    out = run_python("""
        import os, sys
        import torch, torch._dynamo, gymnasium, mujoco, dm_control.mjcf, stable_baselines3
        before = dict(os.environ), torch.get_num_threads()  # what third parties did at import is theirs
        import phyplan_agents, phyplan_agents.phyplan.planning, phyplan_agents.phyplan.pinn
        import phyplan_agents.phyplan.agent
        import baselines.dqn_agent
        assert sys.modules.get("triton", "untouched") is not None, "an import hid triton"
        assert (dict(os.environ), torch.get_num_threads()) == before, set(os.environ.items()) ^ set(before[0].items())
        print("ok")
    """)
    assert out.strip() == "ok"


def test_setup_runtime_hides_triton_without_gpu_and_sets_threads(tmp_path):
    (tmp_path / "triton").mkdir()
    (tmp_path / "triton" / "__init__.py").write_text("raise RuntimeError('a CPU-only machine must not import me')\n")
    out = run_python(f"""
        import os, sys
        sys.path.insert(0, {str(tmp_path)!r})  # a triton that find_spec sees, as where it is installed
        from phyplan_agents.runtime import setup_runtime
        setup_runtime(torch_threads=1)
        import torch
        if torch.cuda.is_available():
            print("gpu")
        else:
            import torch.optim  # imports triton when it can: now it cannot, and needs not
            assert sys.modules["triton"] is None
            print(torch.get_num_threads())
    """)
    assert out.split() in (["gpu"], ["1"])


def test_setup_runtime_does_not_import_torch_to_set_its_threads():
    out = run_python("""
        import importlib.util, sys
        from phyplan_agents.runtime import setup_runtime
        setup_runtime(torch_threads=1)
        assert importlib.util.find_spec("triton") is not None or "torch" not in sys.modules
        import torch
        print(torch.get_num_threads())
    """)
    assert out.strip() == "1"


def test_setup_runtime_rejects_a_bad_thread_count():
    from phyplan_agents.runtime import setup_runtime

    with pytest.raises(ValueError, match="torch_threads must be a positive integer, got 0"):
        setup_runtime(torch_threads=0)


@pytest.mark.parametrize("platform, environment, expected", [
    ("linux", {}, True),
    ("linux", {"DISPLAY": ":0"}, False),
    ("linux", {"WAYLAND_DISPLAY": "wayland-0"}, False),
    ("linux", {"MUJOCO_GL": "osmesa"}, False),
    ("darwin", {}, False),
    ("win32", {}, False),
])
def test_egl_is_chosen_only_on_headless_linux_without_a_user_choice(monkeypatch, platform, environment, expected):
    for name in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.delenv(name, raising=False)
    for name, value in environment.items():
        monkeypatch.setenv(name, value)
    monkeypatch.setattr(sys, "platform", platform)
    assert rendering.needs_headless_egl() is expected


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="headless EGL is a Linux path")
def test_headless_linux_renders_without_mujoco_gl():
    out = run_python("""
        import os, warnings
        warnings.simplefilter("error")  # no GLFW "DISPLAY is missing" warning at import either
        import gymnasium, phyplan_envs
        env = gymnasium.make("phyplan/Launch-v0", render_mode="rgb_array", width=64, height=48)
        env.reset(seed=0)
        frame = env.render()
        print(frame.shape, frame.std() > 0, os.environ.get("MUJOCO_GL"))
    """)
    assert out.strip() == "(48, 64, 3) True None"
