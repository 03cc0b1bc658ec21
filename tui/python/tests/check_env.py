"""The sds_env checks that tests/python_env.rs runs in the venv it built (no pytest needed).

    python check_env.py DATA_DIR REFERENCE.json

DATA_DIR holds the room `ref` the Rust test filled; REFERENCE.json is what the Rust test got
from sds-core directly and from `sds run`'s code for the same scenario and seed: the learner's
observation at every decision, and the metrics rows. Prints one line per check and a closing
"N passed, N failed"; exits non-zero if any failed.
"""

import json
import math
import sys
import tempfile
import traceback
import warnings

import numpy as np
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

import sds_env

DATA = sys.argv[1]
REFERENCE = json.load(open(sys.argv[2]))
CHECKS = []


def check(fn):
    CHECKS.append(fn)
    return fn


def raises(kind, words, fn, *args, **kw):
    """`fn(*args, **kw)` raises `kind` with a message that contains `words`."""
    try:
        fn(*args, **kw)
    except kind as e:
        assert words in str(e), f"{kind.__name__} says {str(e)!r}, expected it to mention {words!r}"
        return
    except Exception as e:  # noqa: BLE001
        raise AssertionError(f"expected {kind.__name__} ({words}), got {type(e).__name__}: {e}") from e
    raise AssertionError(f"expected {kind.__name__} ({words}), nothing was raised")


@check
def gymnasium_check_env_passes_for_a_unicycle_and_a_grid_learner():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # The paper's action box is [-2, 2] px and degrees per tick (the issue asks for it as is).
        warnings.filterwarnings("ignore", message=".*symmetric and normalized space")
        check_env(sds_env.make("three_rooms", data_dir=DATA, no_ghosts=True), skip_render_check=True)
        check_env(sds_env.make("paper_fig5", data_dir=DATA), skip_render_check=True)
        # Through the registry, so that check_env also renders in the other mode ("ansi").
        import gymnasium

        env = gymnasium.make("sds/Sds-v0", scenario="three_rooms", data_dir=DATA, room="ref", render_mode="rgb_array")
        check_env(env.unwrapped)


@check
def pettingzoo_parallel_api_test_passes_with_every_agent_learning():
    env = sds_env.parallel_env("mixed_rooms", data_dir=DATA, room="ref")
    names = ["seeker", "talker-1", "talker-2", "talker-3", "talker-4"]
    assert env.possible_agents == names, env.possible_agents
    parallel_api_test(env, num_cycles=200)
    # Some listed, the others the scenario's own agents.
    parallel_api_test(sds_env.parallel_env("mixed_rooms", data_dir=DATA, agents=["talker-2", "seeker"]), num_cycles=100)


def play(env, seed, n, rng_seed):
    rng = np.random.default_rng(rng_seed)
    obs, _ = env.reset(seed=seed)
    seen, rewards = [obs.tobytes()], []
    for _ in range(n):
        a = rng.uniform(-2.0, 2.0, size=2)
        obs, r, te, tr, _ = env.step(a)
        seen.append(obs.tobytes())
        rewards.append(r)
        if te or tr:
            break
    return seen, rewards


@check
def the_same_seed_and_actions_give_bit_identical_observations():
    a = play(sds_env.make("three_rooms", data_dir=DATA, room="ref"), 11, 400, 5)
    b = play(sds_env.make("three_rooms", data_dir=DATA, room="ref"), 11, 400, 5)
    assert a == b
    c = play(sds_env.make("three_rooms", data_dir=DATA, room="ref"), 12, 400, 5)
    assert c[0] != a[0], "another seed spawns elsewhere"


@check
def expert_actions_replay_sds_run_bit_for_bit():
    ref = REFERENCE
    env = sds_env.make(ref["scenario"], data_dir=DATA, room="ref", agent=ref["agent"], seed=ref["seed"], expert=True)
    obs, info = env.reset()
    assert info["episode_seed"] == ref["episode_seed"], (info, ref["episode_seed"])
    seen = [obs]
    while True:
        obs, _, te, tr, info = env.step(env.expert_action())
        if te or tr:
            break
        seen.append(obs)
    assert len(seen) == len(ref["observations"]), (len(seen), len(ref["observations"]))
    for t, (mine, theirs) in enumerate(zip(seen, ref["observations"])):
        theirs = np.array(theirs, dtype=np.float64)
        assert mine.tobytes() == theirs.tobytes(), f"decision {t}: {mine} != {theirs}"
    row = dict(info["metrics"])
    theirs = dict(next(r for r in ref["metrics"] if r["agent"] == ref["agent"]))
    # The learner's run is labelled as Python's; every number is the same.
    assert row.pop("kind") == "python" and theirs.pop("kind") == ref["kind"]
    assert row == theirs, (row, theirs)


@check
def metrics_every_step_reports_the_run_so_far_and_ends_on_the_final_row():
    ref = REFERENCE
    env = sds_env.make(ref["scenario"], data_dir=DATA, room="ref", agent=ref["agent"], seed=ref["seed"],
                       expert=True, metrics_every_step=True)
    env.reset()
    times, last = [], None
    while True:
        _, _, te, tr, info = env.step(env.expert_action())
        times.append(info["metrics"]["time"])
        last = info
        if te or tr:
            break
    # Each step's row is the run so far: the clock moves on every decision, and the final step
    # holds the row `sds run` reports.
    assert all(b > a for a, b in zip(times, times[1:])), times[:10]
    theirs = dict(next(r for r in ref["metrics"] if r["agent"] == ref["agent"]))
    row = dict(last["metrics"])
    assert row.pop("kind") == "python" and theirs.pop("kind") == ref["kind"]
    assert row == theirs and last["outcome"] == theirs["outcome"]
    quiet = sds_env.make(ref["scenario"], data_dir=DATA, room="ref", agent=ref["agent"], seed=ref["seed"])
    quiet.reset()
    _, _, te, tr, info = quiet.step(quiet.action_space.sample())
    assert te or tr or info == {}, info


@check
def a_saved_python_run_becomes_a_ghost():
    with tempfile.TemporaryDirectory() as d:
        env = sds_env.make("three_rooms", data_dir=d, no_ghosts=True)
        play(env, 4, 300, 1)
        paths = env.save_to_room("mine")
        assert len(paths) == 1 and paths[0].endswith("-you.json"), paths
        again = sds_env.make("three_rooms", data_dir=d, room="mine")
        assert again._sim.ghost_count() == 1
        rec = env.recordings()[0]
        assert rec["agent"]["kind"] == "python" and len(rec["frames"]) == 301
        obs, _ = again.reset(seed=4)
        # The saved run walks again as a ghost: it is among the others the learner sees.
        others = obs[sds_env.OBSERVATION_OWN :].reshape(-1, sds_env.OBSERVATION_PER_OTHER)
        assert any(o[0] == 1.0 and o[6] == 1.0 for o in others), others


@check
def renders_give_the_game_frame_as_text_and_an_image():
    env = sds_env.make("three_rooms", data_dir=DATA, room="ref", render_mode="ansi", ansi_size=(100, 36))
    env.reset(seed=1)
    for _ in range(30):
        env.step([2.0, 0.0])
    text = env.render()
    lines = text.splitlines()
    assert len(lines) == 36 and all(len(l) == 100 for l in lines), (len(lines), {len(l) for l in lines})
    assert "sds_env · three_rooms" in text and "you" in text, text
    img = sds_env.make("three_rooms", data_dir=DATA, room="ref", render_mode="rgb_array", render_scale=0.5)
    img.reset(seed=1)
    for _ in range(30):
        img.step([2.0, 0.0])
    frame = img.render()
    assert frame.shape == (300, 300, 3) and frame.dtype == np.uint8, (frame.shape, frame.dtype)
    colours = {tuple(c) for c in frame.reshape(-1, 3)}
    for c in [(60, 60, 70), (220, 60, 40), (250, 250, 245)]:
        assert c in colours, f"no pixel of colour {c} (walls, learner, floor)"


@check
def the_social_reward_never_pays_more_than_eq22():
    a = play(sds_env.make("crowded", data_dir=DATA, room="ref"), 2, 600, 3)[1]
    b = play(sds_env.make("crowded", data_dir=DATA, room="ref", reward="social"), 2, 600, 3)[1]
    assert len(a) == len(b) and all(math.isfinite(x) for x in a + b)
    assert all(s <= e + 1e-12 for s, e in zip(b, a))
    assert any(s < e for s, e in zip(b, a)), "the crowd came within personal space at least once"


@check
def grid_learners_take_discrete_moves():
    env = sds_env.make("paper_fig5", data_dir=DATA)
    obs, _ = env.reset(seed=0)
    x0 = obs[0]
    obs, r, *_ = env.step(3)  # right: +x by one 10 px move
    assert math.isclose((obs[0] - x0) * 600.0, 10.0, abs_tol=1e-9), (obs[0] - x0) * 600.0
    assert env._sim.tick() == 5, "one decision walks the whole move"
    raises(ValueError, "int in 0..4", env.step, [1.0, 0.0])
    raises(ValueError, "0, 1, 2 or 3", env.step, 7)


@check
def bad_arguments_raise_clear_python_exceptions():
    raises(ValueError, "no bundled scenario `nowhere`", sds_env.make, "nowhere")
    raises(ValueError, "has no agent `nobody`", sds_env.make, "three_rooms", agent="nobody")
    raises(ValueError, "unknown reward", sds_env.make, "three_rooms", reward="money")
    raises(ValueError, "unknown render_mode", sds_env.make, "three_rooms", render_mode="human")
    raises(ValueError, "room", sds_env.make, "three_rooms", data_dir=DATA, room="../x")
    env = sds_env.make("three_rooms", data_dir=DATA, no_ghosts=True)
    raises(RuntimeError, "call reset() first", env.step, [0.0, 0.0])
    env.reset(seed=0)
    raises(ValueError, "shape (2,)", env.step, [1.0, 2.0, 3.0])
    raises(ValueError, "shape (2,)", env.step, 1.0)
    raises(ValueError, "finite", env.step, [float("nan"), 0.0])
    raises(ValueError, "finite", env.step, np.array([0.0, np.inf]))
    env.step([5.0, -5.0])  # beyond the box: clamped to its edge, not an error
    while True:
        *_, te, tr, _ = env.step([0.0, 0.0])
        if te or tr:
            break
    raises(RuntimeError, "episode is over", env.step, [0.0, 0.0])
    par = sds_env.parallel_env("mixed_rooms", data_dir=DATA, no_ghosts=True)
    raises(RuntimeError, "episode is over", par.step, {})
    par.reset(seed=0)
    raises(ValueError, "not playing", par.step, {"ghost-9": [0.0, 0.0]})
    raises(ValueError, "acts now but was given no action", par.step, {"seeker": [0.0, 0.0]})
    raises(ValueError, "has no agent `nobody`", sds_env.parallel_env, "mixed_rooms", agents=["seeker", "nobody"])
    raises(ValueError, "listed twice", sds_env.parallel_env, "mixed_rooms", agents=["seeker", "seeker"])


passed = failed = 0
for fn in CHECKS:
    try:
        fn()
        passed += 1
        print(f"ok   {fn.__name__}", flush=True)
    except Exception:  # noqa: BLE001
        failed += 1
        print(f"FAIL {fn.__name__}\n{traceback.format_exc()}", flush=True)
print(f"{passed} passed, {failed} failed")
sys.exit(1 if failed else 0)
