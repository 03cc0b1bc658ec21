"""An example custom agent: turn towards the goal target and walk there, slowing down near it."""

from sds_sdk import (
    Action,
    Agent,
    AgentInfo,
    Config,
    LogLevel,
    Observation,
    bearing_to,
    clamp_action,
    distance,
    export_agent,
    log,
    param,
    position,
    refuse_unknown_params,
    stop,
    unicycle,
)


class Walker(Agent):
    """Walks towards its goal target; stands still for goals without one."""

    speed: float
    """Top speed in px/tick, from the scenario parameter `speed` (default 1.5)."""

    def init(self, config: Config) -> None:
        refuse_unknown_params(config, ["speed"])
        text = param(config, "speed")
        try:
            self.speed = 1.5 if text is None else float(text)
        except ValueError:
            raise ValueError(f"speed {text!r} is not a number") from None
        log(LogLevel.INFO, f"{config.name} walks at {self.speed} px/tick")

    def info(self) -> AgentInfo:
        return AgentInfo("py-walker", "0.1.0", "walks straight to its goal")

    def act(self, observation: Observation) -> Action:
        target = observation.goal.target
        if target is None:
            return stop()
        turn = bearing_to(observation.pose, target)
        away = distance(position(observation.pose), target)
        # Walk only when roughly facing the target; turn at most 2 degrees per tick.
        v_p = min(away / 10.0, self.speed) if abs(turn) < 45.0 else 0.0
        return unicycle(clamp_action(v_p), clamp_action(turn))


WitWorld = export_agent(Walker)
