"""Episodes of a `Team` for the trainers, each party fed only its own observation and info.

The trainers sit below the evaluation package (training -> baselines -> planners -> envs), so
they do not call `swarmzoo.eval.runner`; this is its episode loop without the record: the env
made with the team's env options (`swarmzoo.baselines.team_run.env_overrides`: ``packets=True``
for the GMP/AMP teams), one `TeamRun` with every party's seed (`party_seeds` of the episode
seed, as the runner gives them), and every step each party in ``env.agents`` (the drones and
the ground station ``gcs``) acting on its own observation and info. The same team, scenario,
overrides and seed fly the very episode the runner flies (``tests/test_training_reassign_cem``
checks it).

`start_team` is the first half (reset the env and the parties) for loops that drive a party
themselves (`swarmzoo.training.reassign_env` makes the station's decisions).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from swarmzoo.baselines.protocol import PartyPolicy, Team
from swarmzoo.baselines.team_run import TeamRun, env_overrides, party_seeds
from swarmzoo.envs import uav_swarm_v2
from swarmzoo.envs.channel import STATION


@dataclass
class TeamEpisode:
    """One finished episode: the env's metrics, the steps taken and the parties that flew it."""

    metrics: dict[str, Any]
    steps: int
    run: TeamRun

    @property
    def station(self) -> PartyPolicy | None:
        """The ground station's policy object (None where the env has no station)."""
        return self.run.parties.get(STATION)


def make_team_env(team: Team, scenario: str, overrides: dict[str, Any] | None = None) -> Any:
    """``uav_swarm_v2.parallel_env(scenario, **overrides)`` with the team's env options."""
    return uav_swarm_v2.parallel_env(scenario, **env_overrides(team, overrides))


def start_team(team: Team, env: Any, seed: int) -> tuple[TeamRun, dict, dict]:
    """Reset ``env`` with ``seed`` and the team's parties with the brief and their own first
    observations; returns ``(run, observations, infos)``."""
    obs, infos = env.reset(seed=int(seed))
    brief = env.unwrapped.brief
    run = TeamRun(team, party_seeds(int(seed), list(obs), brief.n_agents))
    run.reset(brief, obs, infos)
    return run, obs, infos


def run_team_episode(
    team: Team,
    scenario: str,
    seed: int,
    *,
    overrides: dict[str, Any] | None = None,
    max_steps: int | None = None,
    stop: Callable[[], bool] | None = None,
) -> TeamEpisode:
    """Fly one episode of ``team`` (see the module docstring) until the env ends it, after
    ``max_steps`` steps, or as soon as ``stop()`` is true (checked before every step)."""
    env = make_team_env(team, scenario, overrides)
    try:
        run, obs, infos = start_team(team, env, seed)
        steps = 0
        while env.agents and (max_steps is None or steps < max_steps):
            if stop is not None and stop():
                break
            obs, _, _, _, infos = env.step(run.act({a: obs[a] for a in env.agents}, infos))
            steps += 1
        return TeamEpisode(dict(env.unwrapped.episode_metrics()), steps, run)
    finally:
        env.close()
