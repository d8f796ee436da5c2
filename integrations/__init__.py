"""Adapters to the MARL stacks researchers train with (each imports its library lazily).

- `swarmzoo.integrations.torchrl_env.pettingzoo_env`: TorchRL ``PettingZooWrapper`` over the
  parallel env with the right arguments (extra ``torchrl``).
- `swarmzoo.integrations.torchrl_native.SwarmzooVecEnv`: a native TorchRL ``EnvBase`` over the
  batched core (``uav_swarm_v2.vector_env``), batch size ``[B]`` (extra ``torchrl``).
- `swarmzoo.integrations.death_padding.death_padded`: dead drones kept as zero observations until
  their world's episode ends, for SuperSuit's ``pettingzoo_env_to_vec_env_v1`` and SB3 (extra
  ``supersuit``).
- `swarmzoo.integrations.benchmarl_task.SwarmzooTask`: a BenchMARL task (extra ``benchmarl``).
- `swarmzoo.integrations.rllib_train` / ``swarmzoo-rllib``: multi-agent PPO on RLlib's new API
  stack, exported to a registry policy (`swarmzoo.baselines.exported_actor`; extra ``rllib``).
- `swarmzoo.integrations.numeric_infos.FixedInfoKeys`: the same numeric info keys every step
  (what tensor-based stacks need), used by the TorchRL and BenchMARL adapters.
- `swarmzoo.integrations.parties.DronesOnly`: the drones without the ground station ``gcs``
  (which then sends zeros), for the stacks that train one policy over equal spaces.
- ``python -m swarmzoo.integrations.bench``: env steps/s through each stack.

The ground station ``gcs`` (a party of ``uav_swarm_v2``): TorchRL (both adapters) and BenchMARL
make a station that talks (``comm_dim`` / ``packets``) its own group ``"gcs"`` beside ``"uav"``
and leave a mute one out; SuperSuit/SB3 and RLlib drive the drones only (`DronesOnly`).
"""
