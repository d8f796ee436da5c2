"""The imitation warm start shared by both training tasks: returns-to-go and the cloning loop.

`swarmzoo.training.controller_env` (behaviour cloning of the scripted path follower) and
`swarmzoo.training.reassign_env` (of the scripted teacher) collect their own demonstrations and
define their own per-batch loss; `fit` runs the common loop (Adam, a seeded permutation per
epoch, mini-batches) and `discounted_returns` turns a trajectory's rewards into the critic's
targets.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any


def discounted_returns(rewards: Sequence[float], gamma: float) -> list[float]:
    """The discounted return-to-go of every step of one trajectory."""
    g, out = 0.0, []
    for r in reversed(rewards):
        g = r + gamma * g
        out.append(g)
    out.reverse()
    return out


def fit(
    policy: Any,
    n: int,
    batch_loss: Callable[[Any], tuple[Any, dict[str, float]]],
    epochs: int,
    lr: float,
    batch_size: int,
    seed: int,
) -> dict[str, float]:
    """Train ``policy`` for ``epochs`` passes over ``n`` samples with Adam.

    ``batch_loss(idx)`` gets a tensor of sample indices and returns ``(loss, sums)``: the loss to
    minimise and per-statistic sums over the batch. Returns the last epoch's statistics (each
    sum over the epoch divided by ``n``) after its ``"epoch"``; ``{}`` for no epoch.
    """
    import torch as th

    opt = th.optim.Adam(policy.parameters(), lr=lr)
    gen = th.Generator().manual_seed(seed)
    stats: dict[str, float] = {}
    for epoch in range(epochs):
        perm = th.randperm(n, generator=gen)
        totals: dict[str, float] = {}
        for i in range(0, n, batch_size):
            loss, sums = batch_loss(perm[i : i + batch_size])
            opt.zero_grad()
            loss.backward()
            opt.step()
            for k, v in sums.items():
                totals[k] = totals.get(k, 0.0) + v
        stats = {"epoch": epoch, **{k: v / n for k, v in totals.items()}}
    return stats
