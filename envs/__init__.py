"""swarmzoo.envs: the UAV swarm world, its sensors and scenarios, as a PettingZoo parallel env."""

from swarmzoo.envs.brief import CameraModel, MissionBrief
from swarmzoo.envs.channel import STATION, ChannelModel
from swarmzoo.envs.config import EnvConfig, FaultSpec, RewardWeights, ScenarioConfig
from swarmzoo.envs.observation_layout import FLIGHT_STATES, ObsLayout
from swarmzoo.envs.scenario_registry import list_scenarios, load_scenario

__all__ = [
    "FLIGHT_STATES",
    "STATION",
    "CameraModel",
    "ChannelModel",
    "EnvConfig",
    "FaultSpec",
    "MissionBrief",
    "ObsLayout",
    "RewardWeights",
    "ScenarioConfig",
    "list_scenarios",
    "load_scenario",
    "uav_swarm_v2",
]


def __getattr__(name: str):
    # `uav_swarm_v2` pulls in pymunk and pettingzoo; load it on first use so that planners
    # importing `swarmzoo.envs.brief` stay light.
    if name == "uav_swarm_v2":
        import importlib

        return importlib.import_module("swarmzoo.envs.uav_swarm_v2")
    if name in ("uav_swarm_v0", "uav_swarm_v1"):
        raise AttributeError(f"{name}: {REPLACED[name]}")
    raise AttributeError(f"module 'swarmzoo.envs' has no attribute {name!r}")


#: Why each retired env version is gone (the error its name raises).
REPLACED = {
    "uav_swarm_v0": (
        "replaced by uav_swarm_v1 and then uav_swarm_v2; use swarmzoo.envs.uav_swarm_v2 (its "
        "docstring's version history lists the changes)"
    ),
    "uav_swarm_v1": (
        "replaced by uav_swarm_v2: the env carries every message between the parties (the "
        "ground station 'gcs' is an agent; comm_dim floats and byte packets travel through the "
        "env's lossy, delayed channel); use swarmzoo.envs.uav_swarm_v2 (its docstring's version "
        "history lists the changes)"
    ),
}
