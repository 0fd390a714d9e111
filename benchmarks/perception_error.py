"""Error of camera perception per task: the estimated goal centre and object start against the truth.

    python benchmarks/perception_error.py                  # every task, 50 goals each (docs/perception.md)
    python benchmarks/perception_error.py --tasks Launch --goals 10
    python benchmarks/perception_error.py --goals 0 --figure docs/img/perception_views.png

For each task, an env with ``perception="camera"`` is reset ``--goals`` times (seeds 0, 1, ...: goals
from the task's distribution, a fresh sensor-noise draw each); the estimates it puts in the
observation are compared with ``info["goal"]`` and the true start. Reported per task: median and 90th
percentile of the goal and object-start errors (cm, on xy for the goal and in 3-D for the start),
the worst goal error, and the share of goals that the scene hid in part (the goal's pixels counted
against the area of its square projected into the image).

Then, for the tasks with a pillar (Launch, Ricochet), ``--hidden`` goals placed behind it as the
camera sees it (0.1-0.35 m beyond the pillar along the camera's view, up to 3 cm either side), where
the pillar and the ball hide most of the goal: the visible share of the goal and the goal error.

``--shadow-size`` and ``--multisamples`` render the sensor's frames with other renderer settings
(``--shadow-size 4096 --multisamples 4`` are MuJoCo's defaults, the sensor's colour frame before
they changed; its depth then comes from the multisampled pass, not from a separate flat pass as then).

``--figure`` saves each task's first frame (seed 0) at half size with the goal pixels tinted green,
the object's blue, and the estimated goal square outlined in white.
"""
from __future__ import annotations

import argparse
import json

import numpy as np

from phyplan_envs import TASK_NAMES, TASKS, PhyPlanEnv
from phyplan_envs.perception import SENSOR_MULTISAMPLES, SENSOR_SHADOW_SIZE, RGBDSensor

OCCLUDED = 0.9  # a goal with fewer visible pixels than this share of its projected square is part-hidden
PILLAR_TASKS = ("Launch", "Ricochet")  # their pillar stands at the origin


def goal_outline(env: PhyPlanEnv, centre: np.ndarray) -> np.ndarray:
    """Image coordinates (5, 2) of the goal footprint's corners around ``centre``, the first repeated."""
    spec = env.task.goal
    half = spec.half_size + 2 * spec.wall_half_thickness
    corners = [[centre[0] + sx * half, centre[1] + sy * half, spec.height]
               for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1), (-1, -1))]
    return env._sensor.camera(env._simulator.data).project(np.array(corners))[0]


def projected_area(env: PhyPlanEnv, goal: np.ndarray) -> float:
    """Pixels covered by the goal's footprint square projected into the camera (shoelace formula)."""
    x, y = goal_outline(env, goal)[:4].T
    return 0.5 * abs(np.dot(x, np.roll(y, 1)) - np.dot(y, np.roll(x, 1)))


def frame_figure(path: str, tasks: list[str]) -> None:
    """Each task's seed-0 frame, half size, side by side, with the segmentation and the estimate."""
    from PIL import Image, ImageDraw

    from phyplan_envs.perception import ColourSegmenter

    tiles = []
    for task in tasks:
        env = PhyPlanEnv(task, perception="camera", image_observations=True)
        obs, _ = env.reset(seed=0)
        masks = ColourSegmenter().segment(obs["rgb"], obs["depth"], env.description)
        frame = obs["rgb"].astype(float)
        frame[masks.goal] = 0.5 * frame[masks.goal] + (0, 127, 0)
        frame[masks.object] = 0.5 * frame[masks.object] + (0, 0, 127)
        image = Image.fromarray(frame.astype(np.uint8))
        ImageDraw.Draw(image).line([tuple(p) for p in goal_outline(env, obs["goal"])], fill=(255, 255, 255))
        ImageDraw.Draw(image).text((8, 8), task, fill=(0, 0, 0))
        tiles.append(image.resize((image.width // 2, image.height // 2), Image.LANCZOS))
        env.close()
    figure = Image.new("RGB", (sum(t.width for t in tiles), tiles[0].height))
    for index, tile in enumerate(tiles):
        figure.paste(tile, (index * tile.width, 0))
    figure.quantize(colors=255, method=Image.Quantize.FASTOCTREE).save(path, optimize=True)


def camera_env(task: str, renderer: dict[str, int]) -> PhyPlanEnv:
    """An env with camera perception whose sensor renders with ``renderer``'s settings (RGBDSensor's
    ``shadow_size`` and ``multisamples``; none given: the env's own sensor)."""
    env = PhyPlanEnv(task, perception="camera")
    if renderer:
        sensor = env._sensor
        env._sensor = RGBDSensor(sensor.model, sensor.camera_id, sensor.width, sensor.height, sensor.noise,
                                 sensor.depth_range, **renderer)
        sensor.close()
    return env


def measure(task: str, goals: int, renderer: dict[str, int]) -> dict:
    env = camera_env(task, renderer)
    goal_errors, start_errors, occluded = [], [], 0
    for seed in range(goals):
        obs, info = env.reset(seed=seed)
        goal_errors.append(100 * np.linalg.norm(obs["goal"] - info["goal"]))
        start_errors.append(100 * np.linalg.norm(obs["object_start"] - np.asarray(env.task.object.start)))
        occluded += env._perceived.goal_pixels < OCCLUDED * projected_area(env, info["goal"])
    env.close()
    goal_errors, start_errors = np.array(goal_errors), np.array(start_errors)
    return {"task": task, "goals": goals,
            "goal_median_cm": float(np.median(goal_errors)), "goal_p90_cm": float(np.percentile(goal_errors, 90)),
            "goal_max_cm": float(goal_errors.max()),
            "start_median_cm": float(np.median(start_errors)), "start_p90_cm": float(np.percentile(start_errors, 90)),
            "part_hidden": occluded / goals}


def measure_hidden(task: str, goals: int, renderer: dict[str, int]) -> dict:
    env = camera_env(task, renderer)
    camera = np.asarray(env.task.workspace_camera.position[:2])
    away = -camera / np.linalg.norm(camera)
    side = np.array([-away[1], away[0]])
    rng = np.random.default_rng(0)
    errors, visible = [], []
    for seed in range(goals):
        goal = rng.uniform(0.1, 0.35) * away + rng.uniform(-0.03, 0.03) * side
        obs, _ = env.reset(seed=seed, options={"goal": goal})
        errors.append(100 * np.linalg.norm(obs["goal"] - goal))
        visible.append(env._perceived.goal_pixels / projected_area(env, goal))
    env.close()
    return {"task": task, "goals": goals, "visible_median": float(np.median(visible)),
            "goal_median_cm": float(np.median(errors)), "goal_p90_cm": float(np.percentile(errors, 90)),
            "goal_max_cm": float(np.max(errors))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tasks", nargs="+", default=list(TASK_NAMES), choices=list(TASKS),
                        help="default: every task but the held-out ones (perception runs no agent: they may be named)")
    parser.add_argument("--goals", type=int, default=50)
    parser.add_argument("--hidden", type=int, default=20, help="goals behind the pillar per task with one")
    parser.add_argument("--json", help="also write the rows to this file")
    parser.add_argument("--figure", help="save the tasks' first frames with the estimates to this PNG")
    parser.add_argument("--shadow-size", type=int, help="the sensor renderer's shadow map side (default: the env's, "
                        f"{SENSOR_SHADOW_SIZE})")
    parser.add_argument("--multisamples", type=int, help="the sensor renderer's multisamples per pixel (default: "
                        f"the env's, {SENSOR_MULTISAMPLES}; MuJoCo's default is 4)")
    args = parser.parse_args()
    renderer = {name: value for name, value in (("shadow_size", args.shadow_size), ("multisamples", args.multisamples))
                if value is not None}
    if args.figure:
        frame_figure(args.figure, args.tasks)
    if args.goals == 0:
        return
    rows = [measure(task, args.goals, renderer) for task in args.tasks]
    print("| Task | Goal error median (cm) | Goal p90 | Goal max | Start median (cm) | Start p90 | Goals part-hidden |")
    print("|---|---|---|---|---|---|---|")
    for row in rows:
        print(f"| {row['task']} | {row['goal_median_cm']:.2f} | {row['goal_p90_cm']:.2f} | {row['goal_max_cm']:.2f} | "
              f"{row['start_median_cm']:.2f} | {row['start_p90_cm']:.2f} | {row['part_hidden']:.0%} |")
    hidden = [measure_hidden(task, args.hidden, renderer) for task in args.tasks if task in PILLAR_TASKS and args.hidden > 0]
    if hidden:
        print("\n| Task (goals behind the pillar) | Visible share (median) | Goal error median (cm) | Goal p90 | "
              "Goal max |")
        print("|---|---|---|---|---|")
        for row in hidden:
            print(f"| {row['task']} | {row['visible_median']:.0%} | {row['goal_median_cm']:.2f} | "
                  f"{row['goal_p90_cm']:.2f} | {row['goal_max_cm']:.2f} |")
    if args.json:
        with open(args.json, "w") as handle:
            json.dump({"distribution": rows, "behind_the_pillar": hidden}, handle, indent=2)


if __name__ == "__main__":
    main()
