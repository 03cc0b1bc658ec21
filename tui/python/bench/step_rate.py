"""Step rate of sds_env from Python (docs/BENCHMARKS.md, "Python environment").

    python tui/python/bench/step_rate.py [--steps N] [--ghosts G]

Fills a room of G ghosts in a scratch data dir by saving Python-played runs (a wandering
policy on `scenarios/social_data.toml`), then times `env.step` with a trivial constant policy
for one learner among those ghosts only, and for the human agent of `three_rooms` among its
five bundled WASM walkers and the same ghosts. Resets are included in the time.
"""

import argparse
import os
import tempfile
import time

import numpy as np

import sds_env

HERE = os.path.dirname(os.path.abspath(__file__))
SOCIAL_DATA = os.path.join(HERE, "..", "..", "..", "scenarios", "social_data.toml")


def fill(data, ghosts):
    env = sds_env.make(SOCIAL_DATA, data_dir=data, no_ghosts=True)
    rng = np.random.default_rng(0)
    for i in range(ghosts):
        env.reset(seed=i)
        turn = 0.0
        while True:
            turn = float(np.clip(turn + rng.normal(0, 0.3), -2, 2))
            *_, te, tr, _ = env.step(np.array([1.5, turn]))
            if te or tr:
                break
        env.save_to_room("bench")


def rate(env, steps):
    action = np.array([1.0, 0.2])
    env.reset(seed=0)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, te, tr, _ = env.step(action)
        if te or tr:
            env.reset()
    return steps / (time.perf_counter() - start)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--steps", type=int, default=200_000)
    p.add_argument("--ghosts", type=int, default=20)
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as data:
        fill(data, args.ghosts)
        ghosts_only = sds_env.make(SOCIAL_DATA, data_dir=data, room="bench")
        print(f"ghosts only ({ghosts_only._sim.ghost_count()} ghosts): {rate(ghosts_only, args.steps):,.0f} steps/s")
        walkers = sds_env.make("three_rooms", data_dir=data, room="bench")
        n = args.steps // 10
        print(f"three_rooms, 5 wasm walkers + {walkers._sim.ghost_count()} ghosts: {rate(walkers, n):,.0f} steps/s")


if __name__ == "__main__":
    main()
