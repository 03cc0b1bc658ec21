"""sds_sdk: write a Social Distancing Simulator agent in Python, as a WebAssembly component.

Subclass `Agent`, then export it once, at the bottom of the app module::

    WitWorld = export_agent(MyAgent)

componentize-py looks for the class `WitWorld` in the app module and creates a new instance of
it for every call from the host, so nothing stored on it lasts. `export_agent` keeps your agent
at module level instead, which lives as long as the sandbox: one episode.

Units: pixels, ticks (1/60 s) and degrees; y grows upwards; headings are counter-clockwise from
+x in [-180, 180). Unicycle actions are `(v_p px/tick, v_r deg/tick)`, each in [-2, 2].

The types are the ones componentize-py generates from `agents/wit/agent.wit` (dataclasses with
snake_case fields); this module re-exports them and adds the helpers of the Rust `sds-sdk`.
"""

import math
import sys
from typing import List, Optional, Tuple

import wit_world
from componentize_py_types import Err
from wit_world.imports.types import (
    Action,
    AgentInfo,
    Asset,
    Config,
    Gem,
    GemColor,
    Goal,
    GoalKind,
    GoalRules,
    GridMove,
    Key,
    KeyAction,
    KeyEvent,
    Kinematics,
    Kinematics_Grid,
    Kinematics_Unicycle,
    LogLevel,
    Motion,
    Motion_Grid,
    Motion_Unicycle,
    Observation,
    Other,
    Outcome,
    Polyline,
    Pose,
    Rect,
    Room,
    StaticMap,
    UnicycleAction,
    Vec2,
)

__all__ = [
    "ACTION_LIMIT",
    "INTERFACE_VERSION",
    "MAX_DEBUG_POINTS",
    "MAX_DEBUG_POLYLINES",
    "Action",
    "Agent",
    "AgentInfo",
    "Asset",
    "Config",
    "Gem",
    "GemColor",
    "Goal",
    "GoalKind",
    "GoalRules",
    "GridMove",
    "Key",
    "KeyAction",
    "KeyEvent",
    "Kinematics",
    "Kinematics_Grid",
    "Kinematics_Unicycle",
    "LogLevel",
    "Motion",
    "Motion_Grid",
    "Motion_Unicycle",
    "Observation",
    "Other",
    "Outcome",
    "Polyline",
    "Pose",
    "Rect",
    "Room",
    "StaticMap",
    "UnicycleAction",
    "Vec2",
    "add",
    "as_unicycle",
    "asset",
    "bearing_to",
    "center",
    "clamp_action",
    "contains",
    "distance",
    "export_agent",
    "grid",
    "heading",
    "length",
    "log",
    "param",
    "position",
    "refuse_unknown_params",
    "scale",
    "stop",
    "sub",
    "unicycle",
    "with_debug",
    "wrap_degrees",
]

INTERFACE_VERSION = "sds:agent@0.1.0"
"""The interface version this SDK speaks (the WIT package version)."""

ACTION_LIMIT = 2.0
"""Bound on both unicycle action components; larger values fault the agent."""

MAX_DEBUG_POLYLINES = 64
"""At most this many polylines per action, or the agent faults."""

MAX_DEBUG_POINTS = 4096
"""At most this many debug points per action in all, or the agent faults."""


class Agent:
    """An agent: set up once from its `Config`, then asked for one `Action` per tick.

    There is one instance per agent per episode, in a fresh sandbox; attributes set on `self`
    last for the episode. An exception escaping `act` stops the agent for the rest of the
    episode (a fault, with the traceback in the report), as does running past the fuel or
    memory budget.
    """

    def init(self, config: Config) -> None:
        """Sets the agent up before the first tick; raising refuses to play (an init fault)."""

    def info(self) -> AgentInfo:
        """Name, version and a one-line description, reported right after `init`."""
        raise NotImplementedError("an agent must say who it is: override info()")

    def act(self, observation: Observation) -> Action:
        """Chooses the action for this tick."""
        raise NotImplementedError("an agent must act: override act()")

    def end_episode(self, outcome: Outcome) -> None:
        """Called once when the agent's run ends; the default does nothing."""


# The agent of this sandbox. Module state survives between calls, unlike the `WitWorld`
# instances componentize-py makes per call.
_agent: Optional[Agent] = None


def _reason(error: Exception) -> str:
    """An exception as the one-line reason of an init fault."""
    text = str(error).replace("\n", " ")
    return f"{type(error).__name__}: {text}" if text else type(error).__name__


def export_agent(agent_class: type[Agent]) -> type[wit_world.WitWorld]:
    """Registers `agent_class` as this component's agent; assign the result to `WitWorld`."""

    class WitWorld(wit_world.WitWorld):
        """The world's exports, forwarded to the one agent this sandbox holds."""

        def init(self, config: Config) -> AgentInfo:
            global _agent
            agent = agent_class()
            try:
                agent.init(config)
                info = agent.info()
            except Exception as error:
                raise Err(_reason(error)) from error
            _agent = agent
            return info

        def act(self, observation: Observation) -> Action:
            if _agent is None:
                raise RuntimeError("act called before init")
            return _agent.act(observation)

        def end_episode(self, outcome: Outcome) -> None:
            if _agent is not None:
                _agent.end_episode(outcome)

    return WitWorld


def log(level: LogLevel, message: str) -> None:
    """Writes a line to the host's log for this agent (standard error outside WebAssembly)."""
    if sys.platform == "wasi":
        wit_world.log(level, message)
    else:
        print(f"[{level.name.capitalize()}] {message}", file=sys.stderr)


def unicycle(v_p: float, v_r: float) -> Action:
    """A unicycle command: `v_p` px/tick forward, `v_r` deg/tick counter-clockwise."""
    return Action(Motion_Unicycle(UnicycleAction(v_p, v_r)), [])


def grid(step: GridMove) -> Action:
    """A grid move, for agents with grid kinematics."""
    return Action(Motion_Grid(step), [])


def stop() -> Action:
    """Standing still (unicycle)."""
    return unicycle(0.0, 0.0)


def with_debug(action: Action, label: str, points: List[Vec2]) -> Action:
    """Adds a labelled polyline for the UI overlay and returns the action."""
    action.debug.append(Polyline(label, points))
    return action


def as_unicycle(action: Action) -> Optional[Tuple[float, float]]:
    """The unicycle pair `(v_p, v_r)` of an action, or None for a grid move."""
    if isinstance(action.motion, Motion_Unicycle):
        return (action.motion.value.v_p, action.motion.value.v_r)
    return None


def param(config: Config, key: str) -> Optional[str]:
    """The scenario parameter `key`, if given."""
    return next((v for k, v in config.params if k == key), None)


def refuse_unknown_params(config: Config, known: List[str]) -> None:
    """Raises `ValueError` naming the first parameter not in `known`, so a misspelt one refuses
    to play instead of being ignored with its default kept."""
    for key, _ in config.params:
        if key not in known:
            names = ", ".join(known)
            detail = f"known: {names}" if known else "this agent takes none"
            raise ValueError(f"params.{key}: unknown parameter ({detail})")


def asset(config: Config, name: str) -> Optional[bytes]:
    """The asset called `name`, if the scenario gave one."""
    return next((a.data for a in config.assets if a.name == name), None)


def add(a: Vec2, b: Vec2) -> Vec2:
    """The sum `a + b`."""
    return Vec2(a.x + b.x, a.y + b.y)


def sub(a: Vec2, b: Vec2) -> Vec2:
    """The difference `a - b`."""
    return Vec2(a.x - b.x, a.y - b.y)


def scale(v: Vec2, k: float) -> Vec2:
    """The vector `v * k`."""
    return Vec2(v.x * k, v.y * k)


def length(v: Vec2) -> float:
    """Euclidean length."""
    return math.hypot(v.x, v.y)


def distance(a: Vec2, b: Vec2) -> float:
    """Distance from `a` to `b`."""
    return length(sub(b, a))


def heading(v: Vec2) -> float:
    """Direction of the vector in degrees, counter-clockwise from +x, in [-180, 180]."""
    return math.degrees(math.atan2(v.y, v.x))


def position(pose: Pose) -> Vec2:
    """The position part of a pose."""
    return Vec2(pose.x, pose.y)


def bearing_to(pose: Pose, target: Vec2) -> float:
    """Signed turn in degrees, in [-180, 180), that would face `pose` towards `target`."""
    return wrap_degrees(heading(sub(target, position(pose))) - pose.theta)


def center(rect: Rect) -> Vec2:
    """The centre of a rectangle."""
    return Vec2((rect.min.x + rect.max.x) / 2.0, (rect.min.y + rect.max.y) / 2.0)


def contains(rect: Rect, p: Vec2) -> bool:
    """True when `p` lies inside or on the rectangle."""
    return rect.min.x <= p.x <= rect.max.x and rect.min.y <= p.y <= rect.max.y


def wrap_degrees(theta: float) -> float:
    """Wraps an angle in degrees into [-180, 180)."""
    if -180.0 <= theta < 180.0:
        return theta
    # Python's float % takes the divisor's sign, like Rust's rem_euclid, so both SDKs agree.
    wrapped = (theta + 180.0) % 360.0 - 180.0
    return wrapped - 360.0 if wrapped >= 180.0 else wrapped


def clamp_action(v: float) -> float:
    """Clamps a value into the unicycle action range [-2, 2]; NaN stays NaN, as in Rust."""
    # min and max would turn a NaN into a bound and hide the bug; a NaN action faults instead.
    return v if math.isnan(v) else max(-ACTION_LIMIT, min(ACTION_LIMIT, v))
