"""What the realistic setting's camera reset costs, part by part, and what the renderer's options save.

    MUJOCO_GL=egl python benchmarks/render_cost.py                 # Launch, 8 frames per variant
    MUJOCO_GL=egl python benchmarks/render_cost.py --task Bridge --frames 16

Every reset in the realistic setting renders the task's RGB-D workspace camera (an RGB frame, then
a depth frame), adds the sensor noise and runs the perception pipeline; in a learning baseline's fit
that is most of the time (``benchmarks/fit_profile.py``). This script times, side by side in one
run (medians of ``--frames`` repetitions, the variants interleaved so that the machine's load
falls on each alike):

* the RGB frame as MuJoCo renders it by default (``mujoco.Renderer``: the model's 1280 x 960
  framebuffer, a 4096 shadow map, 4x multisampling: what the sensor rendered before) against the
  renderer options one at a time and the sensor's settings now
  (:data:`phyplan_envs.perception.SENSOR_SHADOW_SIZE`, :data:`~phyplan_envs.perception.SENSOR_MULTISAMPLES`,
  an image-sized framebuffer), with the share of pixels each changes;
* both frames as the sensor rendered them before (an RGB pass, then ``mujoco.Renderer``'s depth pass)
  and now (one pass of :class:`phyplan_envs.rendering.RGBDRenderer`), the sensor noise (its table
  draws against normal variates), the colour segmentation (against the whole frame's HSV
  conversion alone) and ``perceive``.

A changed pixel changes what the camera perceives, so every realistic result: the perception error
before and after is ``benchmarks/perception_error.py``'s (``docs/perception.md``).
"""
from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import gymnasium as gym
import mujoco
import numpy as np

import phyplan_envs
from phyplan_envs import perception
from phyplan_envs.rendering import RGBDRenderer, make_renderer
from phyplan_envs.scene import build_scene


def interleaved_ms(jobs: dict[str, Callable[[], object]], repeats: int) -> dict[str, float]:
    """Median milliseconds of each job, run in turn ``repeats`` times after one warm-up round."""
    for job in jobs.values():
        job()
    times: dict[str, list[float]] = {name: [] for name in jobs}
    for _ in range(repeats):
        for name, job in jobs.items():
            start = time.perf_counter()
            job()
            times[name].append(time.perf_counter() - start)
    return {name: 1e3 * float(np.median(values)) for name, values in times.items()}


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
    camera, (height, width) = scene.workspace_camera, (placement.height, placement.width)
    sensor = {"shadow_size": perception.SENSOR_SHADOW_SIZE, "multisamples": perception.SENSOR_MULTISAMPLES}
    renderers = {
        "MuJoCo's default (the sensor before)": mujoco.Renderer(model, height=height, width=width),
        "image-sized framebuffer": make_renderer(model, height, width),
        f"+ shadow map {sensor['shadow_size']} (not 4096)": make_renderer(model, height, width,
                                                                         shadow_size=sensor["shadow_size"]),
        "+ no multisampling": make_renderer(model, height, width, multisamples=0),
        "the sensor now (both)": make_renderer(model, height, width, **sensor),
        "+ no shadows": make_renderer(model, height, width),
        "+ no reflections": make_renderer(model, height, width),
    }
    flags = {"+ no shadows": mujoco.mjtRndFlag.mjRND_SHADOW, "+ no reflections": mujoco.mjtRndFlag.mjRND_REFLECTION}
    for label, renderer in renderers.items():
        renderer.update_scene(data, camera=camera)
        if label in flags:
            renderer.scene.flags[flags[label]] = False
    ms = interleaved_ms({label: renderer.render for label, renderer in renderers.items()}, args.frames)
    reference_label = next(iter(renderers))
    reference = renderers[reference_label].render().copy()
    print(f"\n| RGB frame {width} x {height} | ms | x MuJoCo's default | pixels changed |\n|---|---|---|---|")
    for label, renderer in renderers.items():
        changed = float((renderer.render() != reference).any(axis=2).mean())
        print(f"| {label} | {ms[label]:.1f} | {ms[reference_label] / ms[label]:.2f} | {100 * changed:.2f} % |")
    before = renderers[reference_label]

    def frames_before() -> None:  # the RGB pass, then mujoco.Renderer's depth pass
        before.render()
        before.enable_depth_rendering()
        try:
            before.render()
        finally:
            before.disable_depth_rendering()

    sensor_renderer = RGBDRenderer(model, camera, height, width, reflections=False, **sensor)
    rgb, depth = sensor_renderer.render(data)
    depth[(depth < 0.3) | (depth > 6.0)] = 0.0
    noise, rng = perception.SensorNoise(), np.random.default_rng(0)
    segmenter, description = perception.ColourSegmenter(), env._exact_description
    camera_model = env._sensor.camera(env._simulator.data)
    parts = interleaved_ms({
        "RGB and depth frames before (two passes, MuJoCo's default)": frames_before,
        "RGB and depth frames now (one pass, the sensor's settings)": lambda: sensor_renderer.render(data),
        "sensor noise (RGB and depth)": lambda: noise.apply(rgb, depth, rng),
        "depth normals as table draws": lambda: perception.standard_normal_table()[
            perception.uniform_levels(rng, depth.shape)],
        "depth normals as normal variates": lambda: rng.standard_normal(depth.shape),
        "RGB noise as table draws": lambda: perception.rounded_gaussian_table(noise.rgb_sigma)[
            perception.uniform_levels(rng, rgb.shape)],
        "RGB noise as rounded normal variates": lambda: np.round(
            noise.rgb_sigma * rng.standard_normal(rgb.shape, dtype=np.float32)),
        "colour segmentation": lambda: segmenter.segment(rgb, depth, description),
        "whole-frame HSV conversion": lambda: perception.hsv(rgb),
        "perceive (segmentation and fits)": lambda: perception.perceive(rgb, depth, camera_model, description),
    }, args.frames)
    sensor_renderer.close()
    for renderer in renderers.values():
        renderer.close()
    print("\n| part of the reset | ms |\n|---|---|")
    for label, value in parts.items():
        print(f"| {label} | {value:.1f} |")
    env.close()


if __name__ == "__main__":
    main()
