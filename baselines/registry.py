"""The policy registry: one name -> factory table used by eval and the leaderboard.

``POLICIES`` is a plain dict; a module that adds a policy registers it with
``POLICIES["name"] = factory`` where ``factory(seed=0, **kwargs)`` returns a `Policy`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from swarmzoo.baselines import scripted
from swarmzoo.baselines.protocol import Policy

PolicyFactory = Callable[..., Policy]

POLICIES: dict[str, PolicyFactory] = dict(scripted.SCRIPTED_POLICIES)


def list_policies() -> list[str]:
    """Registered policy names, sorted."""
    return sorted(POLICIES)


def make_policy(name: str, seed: int = 0, **kwargs: Any) -> Policy:
    """A fresh policy by name; unknown names raise `ValueError` listing the valid ones."""
    if not isinstance(name, str) or name not in POLICIES:
        raise ValueError(f"unknown policy {name!r}; valid names: {', '.join(list_policies())}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"make_policy: seed must be an int, got {type(seed).__name__}")
    return POLICIES[name](seed=int(seed), **kwargs)
