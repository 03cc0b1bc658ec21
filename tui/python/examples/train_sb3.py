"""Train a DQN from Stable-Baselines3 on `paper_fig5`, then play it back with `sds replay`.

The learner is the scenario's grid agent (Discrete(4), 10 px moves walked at 2 px per tick)
crossing from the east room to the west room among the room's ghosts; the reward is the paper's
eq. 22 with M = 10, as the bundled DQN's improved preset. The observation is sds_env's own plus a
one-hot of the agent's 30 px cell (like the bundled DQN's position feature: eq. 22's shaping alone
leaves a dead end behind each wall, and a table of cells lets the network remember it).

    python -m venv venv && . venv/bin/activate
    pip install ./tui/python -r tui/python/examples/requirements-sb3.txt
    # the room of ghosts the shipped DQN was trained among (`sds train dqn paper_fig5 --seed 0`
    # seeds the same one when it finds the room empty)
    cargo run --release -- rooms generate --scenario paper_fig5 --room paper_fig5 --players 8 \
        --seed 0 --clear-of-start
    python tui/python/examples/train_sb3.py --timesteps 150000 --seed 0 --out runs/sb3-0
    cargo run --release -- replay sb3-paper_fig5

It writes `episodes.csv` (one row per training episode: steps so far, return, outcome, contacts),
`eval.json` (the greedy policy over `--eval` episodes) and `model.zip`, and saves the first greedy
evaluation episode into the room `--room`, where `sds replay` (or any later run in that room) sees
it as a ghost labelled `python`.
"""

import argparse
import csv
import json
import os
import time

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import DQN
from stable_baselines3.common.callbacks import BaseCallback

import sds_env

# 30 px cells (20 x 20 on the 600 px map): coarse enough that the first layer stays cheap on a
# CPU, fine enough to tell the passages apart.
CELL = 30.0


class CellOneHot(gym.ObservationWrapper):
    """Appends a one-hot of the agent's cell (observation entries 0 and 1 are x/W and y/H)."""

    def __init__(self, env, cell=CELL):
        super().__init__(env)
        w, h = env.unwrapped._sim.map_size()
        self.nx, self.ny = int(np.ceil(w / cell)), int(np.ceil(h / cell))
        self.w, self.h, self.cell = w, h, cell
        base = env.observation_space
        n = self.nx * self.ny
        self.observation_space = gym.spaces.Box(
            low=np.concatenate([base.low, np.zeros(n)]),
            high=np.concatenate([base.high, np.ones(n)]),
            dtype=np.float64,
        )

    def observation(self, obs):
        ix = min(max(int(obs[0] * self.w // self.cell), 0), self.nx - 1)
        iy = min(max(int(obs[1] * self.h // self.cell), 0), self.ny - 1)
        hot = np.zeros(self.nx * self.ny)
        hot[iy * self.nx + ix] = 1.0
        return np.concatenate([obs, hot])


class EpisodeLog(BaseCallback):
    """One CSV row per finished training episode, from the final step's `info["metrics"]`."""

    def __init__(self, path):
        super().__init__()
        self.file = open(path, "w", newline="")
        self.out = csv.writer(self.file)
        self.out.writerow(["timesteps", "episode", "return", "decisions", "outcome", "contacts", "at_fault"])
        self.ret, self.len, self.episodes = 0.0, 0, 0
        self.recent = []

    def _on_step(self):
        self.ret += float(self.locals["rewards"][0])
        self.len += 1
        if self.locals["dones"][0]:
            m = self.locals["infos"][0].get("metrics")
            if m is None:  # ended by the TimeLimit wrapper, not by sds: the run so far
                u = self.training_env.envs[0].unwrapped
                m = next(r for r in u.metrics() if r["agent"] == u.agent)
            self.episodes += 1
            ok = m["outcome"] == "success"
            self.recent = (self.recent + [ok])[-20:]
            self.out.writerow(
                [self.num_timesteps, self.episodes, f"{self.ret:.3f}", self.len, m["outcome"],
                 m["collisions"]["agent"] + m["collisions"]["ghost"], m["contact_blame"]["agent"]]
            )
            self.file.flush()
            if self.episodes % 10 == 0:
                print(f"{self.num_timesteps:>8} steps  episode {self.episodes:>4}  "
                      f"success over the last 20: {100 * np.mean(self.recent):.0f}%", flush=True)
            self.ret, self.len = 0.0, 0
        return True

    def _on_training_end(self):
        self.file.close()


def make_env(seed, data_dir, max_decisions=None):
    kw = {} if data_dir is None else {"data_dir": data_dir}
    env = CellOneHot(sds_env.make("paper_fig5", seed=seed, goal_reward=10.0, **kw))
    # Training episodes end after `max_decisions` moves (the scenario allows 3,000; the way is
    # about 70), so that a young policy's wandering costs less of the step budget.
    return env if max_decisions is None else gym.wrappers.TimeLimit(env, max_episode_steps=max_decisions)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--timesteps", type=int, default=150_000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--eval", type=int, default=20, help="greedy evaluation episodes")
    p.add_argument("--max-decisions", type=int, default=300, help="moves per training episode")
    p.add_argument("--allow-empty-room", action="store_true", help="train even if the room has no ghosts")
    p.add_argument("--out", default="runs/sb3")
    p.add_argument("--room", default="sb3-paper_fig5")
    p.add_argument("--data-dir", default=None, help="sds data directory (default the platform's)")
    a = p.parse_args()
    os.makedirs(a.out, exist_ok=True)

    torch.set_num_threads(1)
    env = make_env(a.seed, a.data_dir, a.max_decisions)
    ghosts = env.unwrapped._sim.ghost_count()
    if ghosts == 0 and not a.allow_empty_room:
        raise SystemExit(
            "the room `paper_fig5` has no ghosts here: seed it first with `sds rooms generate --scenario "
            "paper_fig5 --room paper_fig5 --players 8 --seed 0 --clear-of-start` (or pass --allow-empty-room)"
        )
    print(f"training among {ghosts} ghosts", flush=True)
    model = DQN(
        "MlpPolicy", env, seed=a.seed, learning_rate=5e-4, buffer_size=100_000, learning_starts=2_000,
        batch_size=64, gamma=0.99, train_freq=4, target_update_interval=1_000,
        exploration_fraction=0.3, exploration_final_eps=0.05, policy_kwargs={"net_arch": [128, 128]},
        verbose=0,
    )
    start = time.time()
    model.learn(total_timesteps=a.timesteps, callback=EpisodeLog(os.path.join(a.out, "episodes.csv")))
    train_s = time.time() - start
    model.save(os.path.join(a.out, "model.zip"))

    # Greedy play, under the scenario's own time limit, on episode seeds training never used.
    env = make_env(a.seed, a.data_dir)
    rows = []
    saved = None
    for k in range(a.eval):
        obs, _ = env.reset(seed=10_000 + k)
        done = False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(int(action))
            done = terminated or truncated
        m = info["metrics"]
        rows.append({"episode_seed": 10_000 + k, "outcome": m["outcome"], "time_to_goal": m["time_to_goal"],
                     "contacts": m["collisions"]["agent"] + m["collisions"]["ghost"],
                     "path_length": m["path_length"], "min_distance": m["min_distance"],
                     "personal_space_time": m["personal_space_time"]})
        if saved is None:
            saved = env.unwrapped.save_to_room(a.room)
    success = np.mean([r["outcome"] == "success" for r in rows])
    summary = {"timesteps": a.timesteps, "seed": a.seed, "ghosts": ghosts, "train_seconds": round(train_s, 1),
               "greedy_success": success, "episodes": rows, "saved": saved}
    with open(os.path.join(a.out, "eval.json"), "w") as f:
        json.dump(summary, f, indent=1)
    print(f"trained {a.timesteps} steps in {train_s:.0f} s; greedy success {100 * success:.0f}% "
          f"over {a.eval} episodes; first one saved to room {a.room!r}: {saved}")
    print(f"play it back: cargo run --release -- replay {a.room}")


if __name__ == "__main__":
    main()
