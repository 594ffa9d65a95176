"""Step the simulator from Python as any Gymnasium environment: two generated homes, small
frames, a fixed seed, an agent that walks forward and turns when blocked. Saves the first RGB
frame as a PNG.

    python examples/step_env.py [--steps N] [--frame first_frame.png]
"""

from __future__ import annotations

import argparse

import gymnasium
import imageio.v3 as iio

import voronav  # noqa: F401 (registers voronav/ObjectNav-v1)

FORWARD, TURN_LEFT = 1, 2  # Habitat's action ids (0 Stop, 1 MoveForward, 2 TurnLeft, 3 TurnRight, ...)


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=40)
    p.add_argument("--frame", default="first_frame.png", help="where to save the first RGB frame")
    args = p.parse_args(argv)
    env = gymnasium.make("voronav/ObjectNav-v1", houses="generated:2:0", render_mode="rgb_array",
                         overrides={"env.camera.width": 160, "env.camera.height": 120})
    observation, info = env.reset(seed=0)
    iio.imwrite(args.frame, observation["rgb"])
    print(f"episode {info['episode_id']}: find a {info['object_category']}, {info['distance_to_goal']:.2f} m away")
    for _ in range(args.steps):
        observation, reward, terminated, truncated, info = env.step(TURN_LEFT if info["collided"] else FORWARD)
        if terminated or truncated:
            break
    print(f"after {info['steps']} steps: {info['distance_to_goal']:.2f} m to go, {info['collisions']} collisions, "
          f"walked {info['path_length']:.2f} m")
    env.close()


if __name__ == "__main__":
    main()
