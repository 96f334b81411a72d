"""Steps per second of avplug/ApproachSearch-v0 under a random policy (grid
actions), one environment and a vector of 2 (AsyncVectorEnv, spawn, whose
steps include the autoresets), at full resolution and downscaled. A reset
samples a scene and checks it as `avplug experiment` does, which costs far
more than a step."""

import argparse
import time

import gymnasium as gym
import numpy as np

import avplug  # noqa: F401

ENV_ID = "avplug/ApproachSearch-v0"


def single(downscale, steps, controller):
    env = gym.make(ENV_ID, tier=2, downscale=downscale, controller=controller)
    env.action_space.seed(0)
    obs, info = env.reset(seed=0)
    done_steps, elapsed, episodes, reset_time = 0, 0.0, 0, 0.0
    while done_steps < steps:
        t = time.perf_counter()
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        elapsed += time.perf_counter() - t
        done_steps += 1
        if term or trunc:
            episodes += 1
            t = time.perf_counter()
            obs, info = env.reset(seed=episodes)
            reset_time += time.perf_counter() - t
    return done_steps / elapsed, done_steps / (elapsed + reset_time)


def vector(downscale, steps, controller):
    envs = gym.vector.AsyncVectorEnv(
        [lambda: gym.make(f"avplug.gym:{ENV_ID}", tier=2, downscale=downscale, controller=controller)] * 2,
        context="spawn",
        autoreset_mode=gym.vector.AutoresetMode.NEXT_STEP,
    )
    envs.action_space.seed(0)
    envs.reset(seed=[0, 1])
    envs.step(envs.action_space.sample())
    t = time.perf_counter()
    for _ in range(steps // 2):
        envs.step(envs.action_space.sample())
    elapsed = time.perf_counter() - t
    envs.close()
    # With next-step autoreset, a step after an episode's end is a reset (timed here too).
    return 2 * (steps // 2) / elapsed


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=40)
    parser.add_argument("--controller", default="avplug")
    args = parser.parse_args()
    print(f"{ENV_ID}, tier 2 tabletop, random grid actions, controller {args.controller}")
    for downscale in (1, 4):
        s, with_resets = single(downscale, args.steps, args.controller)
        v = vector(downscale, args.steps, args.controller)
        h, w = -(-480 // downscale), -(-640 // downscale)
        print(
            f"{w}x{h}: {s:6.1f} steps/s (1 env, steps alone), {with_resets:6.1f} steps/s (1 env, with its resets), "
            f"{v:6.1f} steps/s (vector of 2, with resets)"
        )


if __name__ == "__main__":
    main()
