"""What the realistic setting's camera reset costs, and what the renderer's options would save.

    MUJOCO_GL=egl python benchmarks/render_cost.py                 # Launch, 8 frames per variant
    MUJOCO_GL=egl python benchmarks/render_cost.py --task Bridge --frames 16

Every reset in the realistic setting renders the task's RGB-D workspace camera (an RGB frame, then
a depth frame), adds the sensor noise and runs the perception pipeline; in a learning baseline's fit
that is most of the time (``benchmarks/fit_profile.py``). This script times, side by side in one
run, the RGB frame as the env renders it and with one renderer option changed at a time (the
shadow map's size, shadows off, no multisampling), and says how many pixels each changes. None of
the options is bit-identical except where it says 0 pixels: any other would change every realistic
result (the perceived goal and start), so it belongs before a frozen rerun, never after one.
"""
from __future__ import annotations

import argparse
import time

import gymnasium as gym
import mujoco
import numpy as np

import phyplan_envs
from phyplan_envs.rendering import make_renderer
from phyplan_envs.scene import build_scene


def frame_ms(renderer: mujoco.Renderer, data: mujoco.MjData, camera: int, frames: int,
             flags: dict[int, bool] | None = None) -> tuple[float, np.ndarray]:
    """Median milliseconds of one RGB frame of ``camera`` (after a warm-up frame) and the last frame."""
    renderer.update_scene(data, camera=camera)
    for flag, value in (flags or {}).items():
        renderer.scene.flags[flag] = value
    image = renderer.render()
    times = []
    for _ in range(frames):
        start = time.perf_counter()
        image = renderer.render()
        times.append(time.perf_counter() - start)
    return 1e3 * float(np.median(times)), image.copy()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="Launch", choices=phyplan_envs.TASK_NAMES)
    parser.add_argument("--frames", type=int, default=8)
    args = parser.parse_args()
    if args.frames < 1:
        parser.error(f"--frames must be >= 1, got {args.frames}")
    env = gym.make(phyplan_envs.ENV_ID_OF[args.task], setting="realistic").unwrapped
    start = time.perf_counter()
    env.reset(seed=0)
    print(f"{args.task}: first realistic reset {1e3 * (time.perf_counter() - start):.0f} ms (renderer set up)")
    resets = []
    for seed in range(1, args.frames + 1):
        start = time.perf_counter()
        env.reset(seed=seed)
        resets.append(time.perf_counter() - start)
    print(f"realistic reset (RGB + depth + noise + perception): median {1e3 * np.median(resets):.0f} ms")

    scene = build_scene(phyplan_envs.TASKS[args.task]())
    model, data = scene.model, mujoco.MjData(scene.model)
    mujoco.mj_forward(model, data)
    placement = phyplan_envs.TASKS[args.task].workspace_camera
    camera, size = scene.workspace_camera, (placement.height, placement.width)
    variants: list[tuple[str, dict[int, bool], dict[str, int]]] = [
        ("as the env renders it", {}, {}),
        ("shadow map 1024 (not 4096)", {}, {"shadowsize": 1024}),
        ("no shadows", {mujoco.mjtRndFlag.mjRND_SHADOW: False}, {}),
        ("no reflections", {mujoco.mjtRndFlag.mjRND_REFLECTION: False}, {}),
        ("no multisampling", {}, {"offsamples": 0}),
    ]
    reference = None
    print(f"\n| RGB frame {size[1]} x {size[0]} | ms | x the env's | pixels changed |\n|---|---|---|---|")
    for label, flags, quality in variants:
        saved = {name: getattr(model.vis.quality, name) for name in quality}
        for name, value in quality.items():
            setattr(model.vis.quality, name, value)
        renderer = make_renderer(model, *size)
        try:
            ms, image = frame_ms(renderer, data, camera, args.frames, flags)
        finally:
            renderer.close()
            for name, value in saved.items():
                setattr(model.vis.quality, name, value)
        if reference is None:
            reference = (ms, image)
        changed = float((image != reference[1]).any(axis=2).mean())
        print(f"| {label} | {ms:.1f} | {reference[0] / ms:.2f} | {100 * changed:.2f} % |")
    env.close()


if __name__ == "__main__":
    main()
