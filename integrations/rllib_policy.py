"""The exported RLlib actor's registry policy, importable from here as well as from its home,
`swarmzoo.baselines.exported_actor` (a policy, so the baselines layer holds it; this package
trains and exports it: `swarmzoo.integrations.rllib_train`, `swarmzoo.integrations.rllib_export`).
"""

from swarmzoo.baselines.exported_actor import (
    MlpActor,
    RllibDrone,
    make_rllib_policy,
    register_rllib_policy,
    rllib_team,
)

__all__ = ["MlpActor", "RllibDrone", "make_rllib_policy", "register_rllib_policy", "rllib_team"]
