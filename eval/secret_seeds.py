"""Secret seeds: an evaluation run whose episodes no policy can predict, reproducible afterwards.

The public seed ranges (`swarmzoo.envs.seeding`) are for development and training: a policy
that knows the range an episode seed comes from can search it (its own seed, the obstacle map
and the target all follow from the episode seed). An evaluation run instead draws a **base**
(63 bits) and a **salt** (128 bits) from the operating system's entropy (`secrets`), unless it
is given them, and derives

* episode ``i`` of scenario ``s``: ``HMAC-SHA256(salt, "episode|base|s|i")``, and
* the seed of party ``p`` in episode ``e``: ``HMAC-SHA256(salt, "party|base|e|p")``,

each cut to 63 bits and moved above ``2**32``, so no derived seed falls in a public range. Without
the salt, seeing episodes or its own seed tells a policy nothing about another seed (HMAC is a
pseudo-random function). Both values are published in the results after the run
(`SecretSeeds.published`), so anyone can replay every episode (``--seed-base``, ``--seed-salt``).
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
from dataclasses import dataclass
from typing import Any

#: Every derived seed lies in ``[FLOOR, 2**63)``, above the public ranges.
FLOOR = 2**32
_SPAN = 2**63 - FLOOR


def _derive(salt: bytes, message: str) -> int:
    digest = hmac.new(salt, message.encode(), hashlib.sha256).digest()
    return FLOOR + int.from_bytes(digest[:8], "big") % _SPAN


@dataclass(frozen=True)
class SecretSeeds:
    """A run's base and salt (see the module docstring)."""

    base: int
    salt: str

    def __post_init__(self) -> None:
        if (
            isinstance(self.base, bool)
            or not isinstance(self.base, int)
            or not 0 <= self.base < 2**63
        ):
            raise ValueError(f"seed base: must be an int in [0, 2**63), got {self.base!r}")
        try:
            raw = bytes.fromhex(self.salt)
        except (TypeError, ValueError):
            raise ValueError(f"seed salt: must be a hex string, got {self.salt!r}") from None
        if len(raw) < 16:
            raise ValueError(
                f"seed salt: must hold at least 16 bytes (32 hex digits), got {len(raw)}"
            )

    @classmethod
    def draw(cls, base: int | None = None, salt: str | None = None) -> SecretSeeds:
        """The given base and salt, each drawn from OS entropy where not given."""
        return cls(
            base=secrets.randbits(63) if base is None else base,
            salt=secrets.token_hex(16) if salt is None else salt,
        )

    def episode_seeds(self, scenario: str, count: int) -> list[int]:
        """The first ``count`` episode seeds of ``scenario``."""
        key = bytes.fromhex(self.salt)
        return [_derive(key, f"episode|{self.base}|{scenario}|{i}") for i in range(count)]

    def party_seeds(self, episode_seed: int, parties: list[str]) -> dict[str, int]:
        """Each party's seed in the episode seeded ``episode_seed``."""
        key = bytes.fromhex(self.salt)
        return {p: _derive(key, f"party|{self.base}|{int(episode_seed)}|{p}") for p in parties}

    def published(self) -> dict[str, Any]:
        """What the results record after the run."""
        return {"base": self.base, "salt": self.salt, "derivation": "hmac-sha256, see docs"}
