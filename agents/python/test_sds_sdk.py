"""Native tests of the SDK and the example, on the stubs `componentize-py bindings` writes.

Run by `tui/tests/it/python_agent.rs`; by hand, from agents/python:
    componentize-py -d ../wit -w agent bindings /tmp/sds-bindings
    PYTHONPATH=/tmp/sds-bindings:example python3 -m unittest test_sds_sdk
"""

import math
import unittest

import sds_sdk
from componentize_py_types import Err
from sds_sdk import (
    Config,
    Gem,
    GemColor,
    Goal,
    GoalKind,
    GoalRules,
    Kinematics_Unicycle,
    Observation,
    Pose,
    Rect,
    StaticMap,
    Vec2,
)


def config(params: list[tuple[str, str]]) -> Config:
    """A small config with a blue gem at (500, 300)."""
    gem = Gem(GemColor.BLUE, Vec2(500.0, 300.0), 10.0)
    world = StaticMap(600.0, 400.0, [], [gem], [])
    rules = GoalRules(15.0, 150.0, 180, 50.0, 180, 40.0)
    goal = Goal(GoalKind.BLUE_GEM, gem.position)
    return Config(0, "me", Kinematics_Unicycle(), 10.0, goal, world, rules, params, 1, [], 1 / 60, 600)


def observation(pose: Pose, target: Vec2) -> Observation:
    """An observation with nobody around."""
    return Observation(0, pose, None, Goal(GoalKind.POINT, target), 0.0, [], [])


class Geometry(unittest.TestCase):
    """The helpers agree with the Rust SDK's."""

    def test_bearing_turns_the_short_way(self) -> None:
        pose = Pose(0.0, 0.0, 170.0)
        self.assertEqual(round(sds_sdk.bearing_to(pose, Vec2(-1.0, -0.0001))), 10.0)
        self.assertEqual(sds_sdk.wrap_degrees(180.0), -180.0)
        self.assertEqual(sds_sdk.wrap_degrees(-190.0), 170.0)

    def test_clamp_keeps_nan_so_it_faults(self) -> None:
        self.assertEqual(sds_sdk.clamp_action(5.0), 2.0)
        self.assertTrue(math.isnan(sds_sdk.clamp_action(math.nan)))

    def test_rect_and_vectors(self) -> None:
        r = Rect(Vec2(0.0, 0.0), Vec2(4.0, 2.0))
        self.assertEqual(sds_sdk.center(r), Vec2(2.0, 1.0))
        self.assertTrue(sds_sdk.contains(r, Vec2(4.0, 2.0)))
        self.assertEqual(sds_sdk.distance(Vec2(1.0, 1.0), Vec2(4.0, 5.0)), 5.0)
        self.assertEqual(sds_sdk.as_unicycle(sds_sdk.unicycle(1.0, -2.0)), (1.0, -2.0))


class Example(unittest.TestCase):
    """The example through the exported world, as the host calls it: a new `WitWorld` per call."""

    def test_state_lasts_across_calls_on_fresh_instances(self) -> None:
        import app

        info = app.WitWorld().init(config([("speed", "0.5")]))
        self.assertEqual(info.name, "py-walker")
        ahead = app.WitWorld().act(observation(Pose(0.0, 0.0, 0.0), Vec2(100.0, 0.0)))
        self.assertEqual(sds_sdk.as_unicycle(ahead), (0.5, 0.0))

    def test_a_bad_parameter_refuses_to_play_with_the_reason(self) -> None:
        import app

        with self.assertRaises(Err) as refused:
            app.WitWorld().init(config([("speed", "fast")]))
        self.assertEqual(refused.exception.value, "ValueError: speed 'fast' is not a number")
        with self.assertRaises(Err) as misspelt:
            app.WitWorld().init(config([("sped", "1")]))
        self.assertEqual(misspelt.exception.value, "ValueError: params.sped: unknown parameter (known: speed)")


if __name__ == "__main__":
    unittest.main()
