"""What the party server process imports before it forks a worker (`swarmzoo.eval.party_process`):
the policy code and its libraries, so that a worker starts in milliseconds and holds nothing of
the judge."""

import importlib

import numpy  # noqa: F401
import swarmzoo.eval.party_process
import torch
import torch.nn  # noqa: F401

#: The registry's policy modules (imported lazily by `make_team` otherwise).
POLICY_MODULES = (
    "swarmzoo.baselines.registry",
    "swarmzoo.baselines.scripted",
    "swarmzoo.baselines.learned",
    "swarmzoo.baselines.learned_reassign",
    "swarmzoo.baselines.mappo_e2e",
    "swarmzoo.planners.dispatch",
    "swarmzoo.planners.scan_selection",
)

for _name in POLICY_MODULES:
    importlib.import_module(_name)

swarmzoo.eval.party_process.set_dumpable(False)  # the server's memory is closed to the workers
