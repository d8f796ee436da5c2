"""swarmzoo.envs: the UAV swarm world, its sensors and scenarios, as a PettingZoo parallel env."""

from swarmzoo.envs.brief import CameraModel, CommsConfig, MissionBrief
from swarmzoo.envs.config import EnvConfig, FaultSpec, RewardWeights, ScenarioConfig
from swarmzoo.envs.observation_layout import FLIGHT_STATES, ObsLayout
from swarmzoo.envs.scenario_registry import list_scenarios, load_scenario

__all__ = [
    "FLIGHT_STATES",
    "CameraModel",
    "CommsConfig",
    "EnvConfig",
    "FaultSpec",
    "MissionBrief",
    "ObsLayout",
    "RewardWeights",
    "ScenarioConfig",
    "list_scenarios",
    "load_scenario",
    "uav_swarm_v1",
]


def __getattr__(name: str):
    # `uav_swarm_v1` pulls in pymunk and pettingzoo; load it on first use so that planners
    # importing `swarmzoo.envs.brief` stay light.
    if name == "uav_swarm_v1":
        import importlib

        return importlib.import_module("swarmzoo.envs.uav_swarm_v1")
    if name == "uav_swarm_v0":
        raise AttributeError(
            "uav_swarm_v0 was replaced by uav_swarm_v1 (onboard-only observations, a success "
            "rule that fails the mission when a drone crashes, numeric infos, state()); use "
            "swarmzoo.envs.uav_swarm_v1 (its docstring's version history lists the changes)"
        )
    raise AttributeError(f"module 'swarmzoo.envs' has no attribute {name!r}")
