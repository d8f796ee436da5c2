"""Per-step events of `uav_swarm_v1`, as they appear in each agent's info dict.

Every live agent's info holds every event name with an int: 1 (or, for ``collision``, the number
of contacts) if it happened to that agent this step, 0 otherwise. Infos hold nothing else during
an episode, so they are numeric and have the same keys every step (TorchRL, SuperSuit and RLlib
stack them as arrays). On the step the episode ends (success or step limit) each agent's info
also holds ``"episode_metrics"``: the team's episode metrics (numeric; ``time_to_find_s`` absent
when the target was never found), the same numbers as ``env.episode_metrics()``. (Not
``"episode"``: Gymnasium's and SB3's monitors own that key for ``{"r", "l", "t"}``.)
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

#: Event names, in a fixed order.
EVENT_NAMES = ("took_off", "landed", "collision", "crashed", "failed", "target_detected")


def events_of(info: Mapping[str, Any] | None) -> list[str]:
    """The names of the events that fired in one agent's info (``[]`` for None or no events)."""
    if not info:
        return []
    return [e for e in EVENT_NAMES if info.get(e, 0)]
