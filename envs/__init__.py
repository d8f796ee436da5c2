"""swarmzoo.envs: the UAV swarm world, its sensors and scenarios, as a PettingZoo parallel env."""

from swarmzoo.envs.brief import CameraModel, CommsConfig, MissionBrief
from swarmzoo.envs.observation_layout import FLIGHT_STATES, ObsLayout

__all__ = ["CameraModel", "CommsConfig", "MissionBrief", "ObsLayout", "FLIGHT_STATES"]
