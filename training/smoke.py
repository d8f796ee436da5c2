"""The smoke configuration of every trainer: ``swarmzoo-train POLICY --smoke``.

A run of each trainer small enough to finish in well under a minute on two cores (the same
machinery as a full run: its warm start, its rollouts, its checkpoint and metadata), to check
that training works end to end on a new machine before committing to a long run. The numbers
say nothing about what a full run learns.
"""

from __future__ import annotations

from typing import Any

#: policy -> ``{"timesteps": N or None, "overrides": hyperparameter overrides}``.
SMOKE: dict[str, dict[str, Any]] = {
    "controller": {
        "timesteps": 512,
        "overrides": {
            "n_envs": 1,
            "checkpoint_every": 512,
            "env": {"scenarios": ["find_target_9x10"], "n_agents": 2, "episode_steps": 120},
            "ppo": {"n_steps": 256, "batch_size": 256, "n_epochs": 1},
            "bc": {
                "samples": 500,
                "epochs": 1,
                "dagger": {"rounds": 1, "samples": 100, "epochs": 1, "mission_samples": 100},
            },
        },
    },
    "reassign": {
        "timesteps": 256,
        "overrides": {
            "n_envs": 1,
            "checkpoint_every": 256,
            "env": {"scenarios": ["find_target_9x10_random_target"]},
            "ppo": {"n_steps": 128, "batch_size": 64, "n_epochs": 1},
            "bc": {"samples": 100, "epochs": 2},
        },
    },
    "reassign_cem": {
        "timesteps": None,
        "overrides": {
            "cem": {
                "missions": {"find_target": "find_target_9x10_random_target"},
                "generations": 1,
                "population": 2,
                "elite": 1,
                "seeds": 2,
                "workers": 1,
            }
        },
    },
    **{
        name: {
            "timesteps": 256,
            "overrides": {
                "n_envs": 2,
                "checkpoint_every": 10**9,
                "ppo": {"n_steps": 16, "batch_size": 64, "n_epochs": 2},
                "env": {"overrides": {"max_steps": 60}},
            },
        }
        for name in ("mappo_explore", "mappo_find_target")
    },
}
