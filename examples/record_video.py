"""Write an MP4 of one trial (needs the ``video`` extra: imageio + imageio-ffmpeg).

    python examples/record_video.py --task Bounce --seed 0 --out bounce.mp4
    python examples/record_video.py --task Launch --controls -0.6 1.2   # the reference construction's controls

Without ``--controls`` it runs the reference construction with the best of ``--search`` random
control vectors for the context (a quick way to see a good trial). The camera keeps the task's
viewing direction and is moved back until the whole trial is in frame: the object's path (from a
first run of the same trial), the goal and the tools above the start.
"""
import argparse
import math

import gymnasium as gym
import numpy as np

import phyplan_envs
from phyplan_envs.env import PhyPlanEnv
from phyplan_envs.wrappers import ReferenceTools

FOVY_DEGREES = 45.0  # MuJoCo's default vertical field of view, which the scenes keep
MARGIN = 1.1  # room around the framed points


def framing_camera(camera: dict, points: np.ndarray, aspect: float) -> dict:
    """``camera`` (lookat, distance, azimuth, elevation) re-aimed so that every point is in view.

    A point at offset q from the look-at point, seen along the forward axis f, lies in the image
    when its offsets along the camera's up and right axes are within tan(fovy / 2) (times the
    aspect ratio for right) of its depth, distance + q.f; the distance is the smallest for which
    every point does.
    """
    azimuth, elevation = math.radians(camera["azimuth"]), math.radians(camera["elevation"])
    forward = np.array([math.cos(elevation) * math.cos(azimuth), math.cos(elevation) * math.sin(azimuth),
                        math.sin(elevation)])
    right = np.array([math.sin(azimuth), -math.cos(azimuth), 0.0])
    up = np.cross(right, forward)
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    offsets = points - centre
    tan_half = math.tan(math.radians(FOVY_DEGREES) / 2)
    needed = np.maximum(np.abs(offsets @ up) / tan_half, np.abs(offsets @ right) / (tan_half * aspect)) - offsets @ forward
    return {**camera, "lookat": tuple(centre), "distance": MARGIN * float(needed.max())}


def try_controls(env: gym.Env, goal: np.ndarray, controls: np.ndarray) -> tuple:
    """One trial on ``goal``; a fresh context with the same goal when the last one ended."""
    result = env.step(controls)
    if result[2] or result[3]:  # terminated or truncated: the next trial needs a new episode
        env.reset(options={"goal": goal})
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="Launch", choices=phyplan_envs.TASK_NAMES)
    parser.add_argument("--seed", type=int, default=0, help="context seed")
    parser.add_argument("--controls", type=float, nargs="*", help="the reference construction's used controls")
    parser.add_argument("--search", type=int, default=64, help="random control vectors tried without --controls")
    parser.add_argument("--out", default=None, help="output path (default: <task>.mp4)")
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    args = parser.parse_args()
    import imageio.v2 as imageio  # optional dependency: only this example needs it

    env = ReferenceTools(gym.make(phyplan_envs.ENV_ID_OF[args.task]))
    _, reset_info = env.reset(seed=args.seed)
    if args.controls:
        controls = np.array(args.controls)
    else:
        rng = np.random.default_rng(args.seed)
        candidates = rng.uniform(env.action_space.low, env.action_space.high, (args.search, env.action_space.shape[0]))
        rewards = [try_controls(env, reset_info["goal"], c)[1] for c in candidates]
        controls = candidates[int(np.argmax(rewards))]
        print(f"best of {args.search} random controls: R = {max(rewards):.3f}")
    info = try_controls(env, reset_info["goal"], controls)[-1]  # the trial to film: where does it go?
    task = phyplan_envs.TASKS[args.task]()
    pivot_height = env.unwrapped.description.tool_geometry["pendulum"]["pivot_height"]
    points = np.vstack([info["trajectory"].position, (*info["goal"], task.goal.height),
                        np.add(task.object.start, (0.0, 0.0, pivot_height))])  # a striking pendulum's pivot
    task.camera = framing_camera(task.camera, points, args.width / args.height)
    recorder = ReferenceTools(PhyPlanEnv(task, render_mode="rgb_array", record_trials=True,
                                         width=args.width, height=args.height))
    recorder.reset(seed=args.seed)
    _, reward, _, _, info = recorder.step(controls)
    out = args.out or f"{args.task.lower()}.mp4"
    fps = recorder.metadata["render_fps"]
    # Hold the last frame for a second so the outcome is visible.
    frames = info["frames"] + [info["frames"][-1]] * fps
    imageio.mimwrite(out, frames, fps=fps, macro_block_size=1)
    print(f"{out}: {len(frames)} frames, controls {dict(zip(recorder.control_names, np.round(controls, 3).tolist()))}, "
          f"R = {reward:.3f}, event {info['event']}")


if __name__ == "__main__":
    main()
