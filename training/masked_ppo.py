"""PPO with a masked rollout buffer: rows whose agent is out stay out of the loss.

The vectorised swarm envs (`swarmzoo.training.batched_vec.BatchedVecEnv`,
`swarmzoo.training.vec_adapter.ParallelVecEnv`) keep one row per drone, and a drone that crashed
or failed leaves an *inactive* row (zero observation, reward 0) until its world resets. Plain
SB3 PPO trains on those rows too: they take a share of every minibatch, and after the
per-minibatch advantage normalisation their advantages are no longer zero. `MaskedPPO` records,
for every sample, whether its row was live when it acted (the env's ``acted_mask``), computes
returns and advantages over the full buffer as PPO does (inactive rows end an episode at every
step, so nothing is bootstrapped through them), and then draws its minibatches from the live
samples only: the policy, value and entropy terms and the advantage normalisation see live
rows alone. That is a per-sample weight of 1 (live) or 0 (inactive). Everything else is SB3's
PPO, unchanged.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.type_aliases import RolloutBufferSamples


class MaskedRolloutBuffer(RolloutBuffer):
    """A `RolloutBuffer` that also stores each sample's live flag and yields live ones only."""

    mask_source: Any = None  # set by MaskedPPO: a callable giving the acted-on rows' mask

    def reset(self) -> None:
        super().reset()
        self.masks = np.ones((self.buffer_size, self.n_envs), dtype=bool)

    def add(self, *args: Any, **kwargs: Any) -> None:
        if self.mask_source is not None:
            self.masks[self.pos] = self.mask_source()
        super().add(*args, **kwargs)

    @property
    def live_fraction(self) -> float:
        return float(self.masks.mean())

    def get(self, batch_size: int | None = None) -> Generator[RolloutBufferSamples, None, None]:
        assert self.full, "the rollout buffer is not full"
        if not self.generator_ready:
            for name in ("observations", "actions", "values", "log_probs", "advantages", "returns"):
                self.__dict__[name] = self.swap_and_flatten(self.__dict__[name])
            self.flat_masks = self.swap_and_flatten(self.masks[..., None]).reshape(-1)
            self.generator_ready = True
        live = np.flatnonzero(self.flat_masks)
        idx = live[np.random.permutation(len(live))]
        if batch_size is None:
            batch_size = max(len(idx), 1)
        for start in range(0, len(idx), batch_size):
            yield self._get_samples(idx[start : start + batch_size])


class MaskedPPO(PPO):
    """SB3 PPO that leaves inactive rows out of the loss (see the module docstring).

    The env must expose ``acted_mask`` (bool per row: live when the last actions were taken);
    both swarmzoo adapters do. Construction takes PPO's arguments.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("rollout_buffer_class", MaskedRolloutBuffer)
        super().__init__(*args, **kwargs)

    def _setup_model(self) -> None:
        self.rollout_buffer_class = MaskedRolloutBuffer  # also when loaded from a checkpoint
        super()._setup_model()
        if isinstance(self.rollout_buffer, MaskedRolloutBuffer):
            self.rollout_buffer.mask_source = self._acted_mask

    def _acted_mask(self) -> np.ndarray:
        env = self.env
        while not hasattr(env, "acted_mask") and hasattr(env, "venv"):
            env = env.venv
        if not hasattr(env, "acted_mask"):
            raise TypeError(
                f"MaskedPPO: the env {type(self.env).__name__} has no acted_mask; "
                "use BatchedVecEnv or ParallelVecEnv"
            )
        return np.asarray(env.acted_mask, dtype=bool)

    def collect_rollouts(self, *args: Any, **kwargs: Any) -> bool:
        ok = super().collect_rollouts(*args, **kwargs)
        self.logger.record("rollout/live_fraction", self.rollout_buffer.live_fraction)
        return ok
