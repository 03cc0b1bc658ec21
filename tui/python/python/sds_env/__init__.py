"""sds_env: the Social Distancing Simulator as Gymnasium and PettingZoo environments.

    import sds_env
    env = sds_env.make("three_rooms", seed=0)            # a gymnasium.Env
    obs, info = env.reset()
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

    par = sds_env.parallel_env("crowded")                # a pettingzoo.ParallelEnv

The simulation is sds-core itself (a Rust extension, ``sds_env._sds``): the agents Python does
not drive are the scenario's own WASM agents and the ghosts of a room, stepped exactly as
``sds run`` steps them, so ``reset(seed=s)`` and the same actions give the same episode, bit for
bit, as ``sds run --seed s``. docs/DESIGN.md ("Python environments") documents the observation,
the action spaces and the rewards.
"""

from __future__ import annotations

import json
import math
from typing import Any, Optional, Sequence

import gymnasium
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from . import _sds

__all__ = ["SdsEnv", "SdsParallelEnv", "make", "parallel_env", "OBSERVATION_OWN", "OBSERVATION_PER_OTHER"]

OBSERVATION_OWN: int = _sds.OBSERVATION_OWN
"""Entries about the agent itself at the start of every observation."""
OBSERVATION_PER_OTHER: int = _sds.OBSERVATION_PER_OTHER
"""Entries per listed other agent."""

RENDER_MODES = ["ansi", "rgb_array"]


def _observation_space(sim: _sds.Sim, k: int) -> spaces.Box:
    """The Box of the observation vector, bounds per entry (see docs/DESIGN.md)."""
    w, h = sim.map_size()
    diag = math.hypot(w, h) / w
    n = sim.observation_len()
    low = np.full(n, -1.0)
    high = np.full(n, 1.0)
    # own: x/W, y/H in [0, 1]; distance to the goal in [0, diag]; flags, progress, time in [0, 1].
    for i in (0, 1, 9, 10, 11):
        low[i] = 0.0
    high[8] = diag
    low[8] = 0.0
    low[12:OBSERVATION_OWN] = 0.0
    for j in range(k):
        base = OBSERVATION_OWN + j * OBSERVATION_PER_OTHER
        low[base] = 0.0  # present
        low[base + 3], high[base + 3] = 0.0, diag  # distance
        low[base + 6] = 0.0  # ghost
    return spaces.Box(low=low, high=high, dtype=np.float64)


def _action_space(grid_step: Optional[float]) -> spaces.Space:
    if grid_step is None:
        return spaces.Box(low=-2.0, high=2.0, shape=(2,), dtype=np.float64)
    return spaces.Discrete(4)


def _check_unicycle(action: Any) -> np.ndarray:
    a = action if type(action) is np.ndarray else np.asarray(action, dtype=np.float64)
    if a.shape != (2,):
        raise ValueError(f"a unicycle action has shape (2,) ([v_p, v_r]), got shape {a.shape}")
    return a


def _check_grid(action: Any) -> int:
    if isinstance(action, (bool, np.bool_)):
        raise ValueError("a grid action is an int in 0..4, got a bool")
    if isinstance(action, (int, np.integer)):
        return int(action)
    a = np.asarray(action)
    if a.shape == () and np.issubdtype(a.dtype, np.integer):
        return int(a)
    raise ValueError(f"a grid action is an int in 0..4 (0 up, 1 down, 2 left, 3 right), got {action!r}")


def _sim(scenario: str, learners: Optional[Sequence[str]], kw: dict) -> _sds.Sim:
    if not isinstance(scenario, str):
        raise TypeError(f"scenario must be a bundled name or a path to a .toml file, got {scenario!r}")
    trail = 240 if kw.pop("render_mode", None) is not None else 0
    data_dir = kw.pop("data_dir", None)
    return _sds.Sim(
        scenario,
        learners=list(learners) if learners is not None else None,
        data_dir=str(data_dir) if data_dir is not None else None,
        trail=trail,
        **kw,
    )


class _Rendering:
    """Shared by both environments: ansi and rgb_array frames, saving to a room."""

    _sim: _sds.Sim
    render_mode: Optional[str]
    render_scale: float
    ansi_size: tuple

    def render(self):
        """The frame of the current tick: text for "ansi", an (H, W, 3) uint8 array for "rgb_array"."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode; make the env with render_mode=...")
            return None
        if self.render_mode == "ansi":
            return self._sim.render_ansi(*self.ansi_size)
        h, w, px = self._sim.render_rgb(self.render_scale)
        return np.frombuffer(px, dtype=np.uint8).reshape(h, w, 3).copy()

    def save_to_room(self, room: str, all_agents: bool = False) -> list:
        """Saves the Python-driven runs of the current episode to `room` (in the data dir), so
        they replay as ghosts in later games; `all_agents` saves every live agent's run."""
        return self._sim.save(room, all_agents)

    def recordings(self) -> list:
        """Every live agent's recording so far, as dicts of the recording format (docs/FORMATS.md)."""
        return [json.loads(r) for r in self._sim.recordings_json()]

    def metrics(self) -> list:
        """Every live agent's metrics so far, as the rows of `sds run --json`."""
        return json.loads(self._sim.metrics_json())


def _check_render_mode(render_mode: Optional[str]) -> None:
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(f"unknown render_mode {render_mode!r}: use one of {RENDER_MODES} or None")


class SdsEnv(_Rendering, gymnasium.Env):
    """One learning agent of a scenario among its other agents and a room's ghosts.

    Arguments: `scenario` (a bundled name or a .toml path), `room` (ghosts; default the
    scenario's `ghosts` room, `no_ghosts=True` for none), `agent` (the learner's name; default the
    human agent, else the first), `seed` (the master seed of the first reset without a seed, as
    `sds run --seed`), `data_dir` (default the one `sds` uses), `k` (others listed, default 8),
    `reward` ("eq22" or "social"), `goal_reward` (eq. 22's M; default the decision budget),
    `contact_penalty` and `personal_space_penalty` (the social reward's terms), `cell` (px of the
    unicycle's revisit cells), `expert` (keep the scenario's controller for the learner, see
    `expert_action`), `render_mode` ("ansi", "rgb_array" or None), `render_scale`, `ansi_size`,
    `metrics_every_step` (every step's `info["metrics"]` is the learner's row so far, as the final
    step's is; off by default because it costs a JSON round trip per step).
    """

    metadata = {"render_modes": RENDER_MODES, "render_fps": 60}

    def __init__(
        self,
        scenario: str,
        room: Optional[str] = None,
        agent: Optional[str] = None,
        seed: int = 0,
        *,
        render_mode: Optional[str] = None,
        render_scale: float = 1.0,
        ansi_size: tuple = (100, 36),
        metrics_every_step: bool = False,
        **kw,
    ):
        _check_render_mode(render_mode)
        self.metrics_every_step = bool(metrics_every_step)
        self._sim = _sim(scenario, [agent] if agent is not None else None, dict(kw, room=room, render_mode=render_mode))
        self.render_mode = render_mode
        self.render_scale = float(render_scale)
        self.ansi_size = tuple(ansi_size)
        self.agent = self._sim.learner_names()[0]
        k = kw.get("k", 8)
        self._grid = self._sim.grid_steps()[0] is not None
        self.observation_space = _observation_space(self._sim, k)
        self.action_space = _action_space(self._sim.grid_steps()[0])
        self._base_seed = int(seed)
        self._started = False

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        if seed is None and not self._started:
            seed = self._base_seed
        self._started = True
        self._sim.reset(None if seed is None else int(seed))
        obs = np.frombuffer(self._sim.observe(0), dtype=np.float64).copy()
        return obs, {"episode_seed": self._sim.episode_seed()}

    def step(self, action):
        if self._grid:
            b, reward, terminated, truncated = self._sim.step_grid(_check_grid(action))
        else:
            a = _check_unicycle(action)
            b, reward, terminated, truncated = self._sim.step_unicycle(float(a[0]), float(a[1]))
        obs = np.frombuffer(b, dtype=np.float64).copy()
        if terminated or truncated:
            rows = self.metrics()
            mine = next(r for r in rows if r["agent"] == self.agent)
            info = {"metrics": mine, "episode_metrics": rows, "outcome": mine["outcome"]}
        elif self.metrics_every_step:
            info = {"metrics": next(r for r in self.metrics() if r["agent"] == self.agent)}
        else:
            info = {}
        return obs, reward, terminated, truncated, info

    def expert_action(self):
        """The action the scenario's own agent for the learner would take now (needs expert=True):
        play it and the episode is the one `sds run` plays."""
        a = self._sim.expert_action(0)
        return a if self._grid else np.array(a, dtype=np.float64)

    def close(self):
        self._sim.close()


class SdsParallelEnv(_Rendering, ParallelEnv):
    """A PettingZoo ParallelEnv: every listed agent of a scenario learns from Python, among the
    scenario's other agents and a room's ghosts. `agents` lists the learners' names (default:
    every agent of the scenario); the other arguments are SdsEnv's."""

    metadata = {"name": "sds_v0", "render_modes": RENDER_MODES, "render_fps": 60, "is_parallelizable": True}

    def __init__(
        self,
        scenario: str,
        room: Optional[str] = None,
        agents: Optional[Sequence[str]] = None,
        seed: int = 0,
        *,
        render_mode: Optional[str] = None,
        render_scale: float = 1.0,
        ansi_size: tuple = (100, 36),
        metrics_every_step: bool = False,
        **kw,
    ):
        _check_render_mode(render_mode)
        self.metrics_every_step = bool(metrics_every_step)
        if isinstance(agents, str):
            raise TypeError("agents is a list of agent names")
        # "*" asks the simulation for every agent of the scenario.
        self._sim = _sim(scenario, ["*"] if agents is None else agents, dict(kw, room=room, render_mode=render_mode))
        self.render_mode = render_mode
        self.render_scale = float(render_scale)
        self.ansi_size = tuple(ansi_size)
        self.possible_agents = self._sim.learner_names()
        self.agents = []
        k = kw.get("k", 8)
        steps = self._sim.grid_steps()
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self._grid = {a: s is not None for a, s in zip(self.possible_agents, steps)}
        self._observation_spaces = {a: _observation_space(self._sim, k) for a in self.possible_agents}
        self._action_spaces = {a: _action_space(s) for a, s in zip(self.possible_agents, steps)}
        self._base_seed = int(seed)
        self._started = False

    def observation_space(self, agent):
        return self._observation_spaces[agent]

    def action_space(self, agent):
        return self._action_spaces[agent]

    def _obs(self, agent):
        return np.frombuffer(self._sim.observe(self._index[agent]), dtype=np.float64).copy()

    def reset(self, seed: Optional[int] = None, options: Optional[dict] = None):
        if seed is None and not self._started:
            seed = self._base_seed
        self._started = True
        self._sim.reset(None if seed is None else int(seed))
        self.agents = list(self.possible_agents)
        return {a: self._obs(a) for a in self.agents}, {a: {} for a in self.agents}

    def step(self, actions: dict):
        if not self.agents:
            raise RuntimeError("the episode is over: call reset() to start another")
        unknown = set(actions) - set(self.agents)
        if unknown:
            raise ValueError(f"actions for agents that are not playing: {sorted(unknown)}")
        given = []
        for a in self.possible_agents:
            act = actions.get(a)
            if act is None or a not in self.agents:
                given.append(None)
            elif self._grid[a]:
                given.append(_check_grid(act))
            else:
                given.append(_check_unicycle(act).tolist())
        results = self._sim.step(given)
        obs, rewards, terms, truncs, infos = {}, {}, {}, {}, {}
        ended = []
        rows = None
        for a in self.agents:
            r = results[self._index[a]]
            reward, terminated, truncated = r if r is not None else (0.0, False, True)
            obs[a] = self._obs(a)
            rewards[a], terms[a], truncs[a] = reward, terminated, truncated
            infos[a] = {}
            if terminated or truncated:
                if rows is None:
                    rows = self.metrics()
                mine = next(row for row in rows if row["agent"] == a)
                infos[a] = {"metrics": mine, "outcome": mine["outcome"]}
                ended.append(a)
            elif self.metrics_every_step:
                if rows is None:
                    rows = self.metrics()
                infos[a] = {"metrics": next(row for row in rows if row["agent"] == a)}
        self.agents = [a for a in self.agents if a not in ended]
        return obs, rewards, terms, truncs, infos

    def close(self):
        self._sim.close()


def make(scenario: str, room: Optional[str] = None, agent: Optional[str] = None, seed: int = 0, **kw) -> SdsEnv:
    """A gymnasium.Env for one learning agent of `scenario` (see SdsEnv for the arguments)."""
    return SdsEnv(scenario, room=room, agent=agent, seed=seed, **kw)


def parallel_env(scenario: str, room: Optional[str] = None, agents: Optional[Sequence[str]] = None, seed: int = 0, **kw):
    """A pettingzoo.ParallelEnv where every listed agent learns (see SdsParallelEnv)."""
    return SdsParallelEnv(scenario, room=room, agents=agents, seed=seed, **kw)


gymnasium.register(id="sds/Sds-v0", entry_point="sds_env:SdsEnv", disable_env_checker=True)
