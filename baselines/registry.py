"""The policy registry: one name -> team factory table used by eval and the leaderboard.

``POLICIES`` is a plain dict; a module that adds a policy registers it with
``POLICIES["name"] = factory`` where ``factory(**kwargs)`` returns a
`swarmzoo.baselines.protocol.Team` (each party's policy is then built from its own seed). The learned
policies are registered lazily (their module, and torch, load only when one is made), so the
registry works on a core install without the ``train`` extra.
"""

from __future__ import annotations

import functools
import importlib
from collections.abc import Callable
from typing import Any

from swarmzoo.baselines import scripted
from swarmzoo.baselines.protocol import Team

TeamFactory = Callable[..., Team]


def _lazy(module: str, attr: str) -> TeamFactory:
    def factory(**kwargs: Any) -> Team:
        return getattr(importlib.import_module(module), attr)(**kwargs)

    factory.__name__ = attr
    return factory


POLICIES: dict[str, TeamFactory] = dict(scripted.SCRIPTED_POLICIES)
POLICIES["gmp_learned_controller"] = _lazy(
    "swarmzoo.baselines.learned", "make_gmp_learned_controller"
)
POLICIES["learned_reassign"] = _lazy("swarmzoo.baselines.learned", "make_learned_reassign")
POLICIES["learned_reassign_ppo"] = _lazy("swarmzoo.baselines.learned", "make_learned_reassign_ppo")
POLICIES["mappo_e2e"] = _lazy("swarmzoo.baselines.mappo_e2e", "make_mappo_e2e")
# The scripted teacher of learned_reassign and learned_reassign_ppo, on the leaderboard beside
# them (the teacher of gmp_learned_controller is the scripted path follower: gmp_paper).
POLICIES["learned_reassign_teacher"] = _lazy(
    "swarmzoo.baselines.learned_reassign", "make_learned_reassign_teacher"
)

#: Reference teams: made by name like the policies, but no policy of the registry's list
#: (`list_policies`), since they run only where what they need is published and rank nowhere.
#: ``oracle_published_target`` flies to a scenario's published target (``target=(x, y, z)``,
#: `swarmzoo.baselines.published_target_oracle`); the leaderboard shows it beside the lower bound.
REFERENCE_POLICIES: dict[str, TeamFactory] = {
    "oracle_published_target": _lazy(
        "swarmzoo.baselines.published_target_oracle", "make_oracle_published_target"
    ),
}


#: Environment variable naming exported policies to register in every process that imports the
#: registry (worker processes too): ``NAME=PATH`` entries separated by ``;`` (see
#: `register_export`; ``swarmzoo-eval --rllib-policy NAME=PATH`` sets it).
EXPORTS_ENV = "SWARMZOO_RLLIB_POLICIES"


def register_export(name: str, path: str) -> str:
    """Register the RLlib export at ``path`` (a ``.npz`` from ``swarmzoo-rllib --out``) as
    policy ``name`` in this process and, through `EXPORTS_ENV`, in processes started from it."""
    import os

    from swarmzoo.baselines.exported_actor import register_rllib_policy

    register_rllib_policy(name, path)
    entries = [e for e in os.environ.get(EXPORTS_ENV, "").split(";") if e]
    entries = [e for e in entries if e.split("=", 1)[0] != name] + [f"{name}={path}"]
    os.environ[EXPORTS_ENV] = ";".join(entries)
    return name


def _register_env_exports() -> None:
    import os

    for entry in os.environ.get(EXPORTS_ENV, "").split(";"):
        if "=" in entry:
            name, path = entry.split("=", 1)
            POLICIES[name] = functools.partial(
                _lazy("swarmzoo.baselines.exported_actor", "make_rllib_policy"), path=path
            )


_register_env_exports()


#: A policy name ``benchmarl:<folder>`` is the BenchMARL export in that folder
#: (`swarmzoo.baselines.benchmarl_actor`): the name carries its path, so every process builds it.
BENCHMARL_PREFIX = "benchmarl:"


def list_policies() -> list[str]:
    """Registered policy names, sorted (the reference teams, `REFERENCE_POLICIES`, are not)."""
    return sorted(POLICIES)


def make_team(name: str, **kwargs: Any) -> Team:
    """The `Team` registered as ``name`` (a policy, a reference team or a ``benchmarl:<folder>``
    export: `BENCHMARL_PREFIX`); unknown names raise
    `ValueError` listing the valid ones (with the closest match first)."""
    for table in (POLICIES, REFERENCE_POLICIES):
        if isinstance(name, str) and name in table:
            return table[name](**kwargs)
    if isinstance(name, str) and name.startswith(BENCHMARL_PREFIX):
        factory = _lazy("swarmzoo.baselines.benchmarl_actor", "make_benchmarl_policy")
        return factory(path=name[len(BENCHMARL_PREFIX) :], name=name, **kwargs)
    import difflib

    valid = [*list_policies(), *sorted(REFERENCE_POLICIES)]
    close = difflib.get_close_matches(str(name), valid, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    raise ValueError(f"unknown policy {name!r}{hint}; valid names: {', '.join(valid)}")


def team_factory(checkpoint: str | None = None):
    """``name -> Team`` for the evaluation runner: `make_team`, with ``checkpoint=`` for the
    learned policies (a picklable callable, so worker processes can build it)."""
    import functools

    if checkpoint is None:
        return make_team
    return functools.partial(_make_with_checkpoint, checkpoint=str(checkpoint))


#: Registered policies that take ``checkpoint=`` (their learned part's file).
CHECKPOINT_POLICIES = (
    "gmp_learned_controller",
    "learned_reassign",
    "learned_reassign_ppo",
    "mappo_e2e",
)


def _make_with_checkpoint(name: str, checkpoint: str) -> Team:
    if name not in CHECKPOINT_POLICIES:
        raise ValueError(
            f"{name}: takes no checkpoint; the learned policies are {list(CHECKPOINT_POLICIES)}"
        )
    return make_team(name, checkpoint=checkpoint)
