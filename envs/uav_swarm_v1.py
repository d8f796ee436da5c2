"""``uav_swarm_v1`` is retired: importing it raises an ImportError that names ``uav_swarm_v2``."""

from swarmzoo.envs import REPLACED

raise ImportError(f"swarmzoo.envs.uav_swarm_v1 was {REPLACED['uav_swarm_v1']}")
