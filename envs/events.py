"""Per-step events of `uav_swarm_v2`, as they appear in each agent's info dict.

Every live agent's info holds every event name with an int: 1 (or, for ``collision``, the number
of contacts) if it happened to that agent this step, 0 otherwise. Infos hold nothing else during
an episode, so they are numeric and have the same keys every step (TorchRL, SuperSuit and RLlib
stack them as arrays). On the step the episode ends (success or step limit) each agent's info
also holds ``"episode_metrics"``: the team's episode metrics (numeric; ``time_to_find_s`` absent
when the target was never found), the same numbers as ``env.episode_metrics()``. (Not
``"episode"``: Gymnasium's and SB3's monitors own that key for ``{"r", "l", "t"}``.)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from swarmzoo.envs.channel import STATION

#: Event names, in a fixed order.
EVENT_NAMES = ("took_off", "landed", "collision", "crashed", "failed", "target_detected")


def events_of(info: Mapping[str, Any] | None) -> list[str]:
    """The names of the events that fired in one agent's info (``[]`` for None or no events)."""
    if not info:
        return []
    return [e for e in EVENT_NAMES if info.get(e, 0)]


_NO_EVENTS = dict.fromkeys(EVENT_NAMES, 0)


def party_infos(
    events: np.ndarray | None,
    names: list[str],
    index: Mapping[str, int],
    final_metrics: Mapping[str, Any] | None = None,
) -> dict[str, dict]:
    """The info dict of every party in ``names``: each drone's row of ``events`` (``(n,
    len(EVENT_NAMES))`` ints, None: no event), the station's empty; with ``final_metrics`` (the
    last step) each also holds ``episode_metrics`` (numeric, NaN entries left out)."""
    if events is None:
        out = {a: dict(_NO_EVENTS) for a in names if a != STATION}
    else:
        rows = events.tolist()
        out = {a: dict(zip(EVENT_NAMES, rows[index[a]])) for a in names if a != STATION}
    if STATION in names:
        out[STATION] = {}
    if final_metrics is not None:
        ep = {
            k: (float(v) if isinstance(v, float) else int(v))
            for k, v in final_metrics.items()
            if not (isinstance(v, float) and math.isnan(v))
        }
        for a in names:
            out[a]["episode_metrics"] = dict(ep)
    return out
