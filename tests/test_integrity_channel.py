"""The env's channel is the only link (benchmark integrity, ``uav_swarm_v2``).

In v1 a team simulated its own network from the brief's ``comms`` values, so a team that handed
its planners a brief with loss and latency set to 0 flew ``explore_20x30_lossy`` as if on a
perfect link (54.1 s instead of 65.8 s on seed 1,000,000 for ``learned_reassign``). Now the env
carries every message: whatever the parties believe about the link changes nothing, and the
episode is the honest one bit for bit.
"""

from __future__ import annotations

import dataclasses
import hashlib

import numpy as np
import pytest
from swarmzoo.baselines.protocol import Team
from swarmzoo.baselines.registry import make_team
from swarmzoo.baselines.team_run import TeamRun, env_overrides, party_seeds
from swarmzoo.envs import uav_swarm_v2


class PerfectLinkBelief:
    """Hands the wrapped party a brief whose channel has no loss and no latency."""

    def __init__(self, inner) -> None:
        self.inner = inner

    def reset(self, brief, observation, info) -> None:
        comms = dataclasses.replace(brief.comms, latency_s=0.0, loss_prob=0.0, jitter_s=0.0)
        self.inner.reset(dataclasses.replace(brief, comms=comms), observation, info)

    def act(self, observation, info):
        return self.inner.act(observation, info)


def believing_perfect_link(name: str) -> Team:
    inner = make_team(name)
    return Team(
        f"{name}_perfect_link",
        lambda a, s: PerfectLinkBelief(inner.make_drone(a, s)),
        lambda s: PerfectLinkBelief(inner.make_station(s)),
        inner.env_options,
    )


def _play(team: Team, scenario: str, seed: int):
    """Metrics, channel stats and a digest of every observation and action of one episode."""
    env = uav_swarm_v2.parallel_env(scenario, **env_overrides(team, {}))
    obs, infos = env.reset(seed=seed)
    run = TeamRun(team, party_seeds(seed, list(obs), env.n))
    run.reset(env.brief, obs, infos)
    digest = hashlib.sha256()
    while env.agents:
        act = run.act({a: obs[a] for a in env.agents}, infos)
        for a in sorted(act):
            digest.update(a.encode() + np.ascontiguousarray(act[a]).tobytes())
        obs, _r, _te, _tr, infos = env.step(act)
        for a in sorted(obs):
            digest.update(obs[a].tobytes())
    m = {k: repr(v) for k, v in env.episode_metrics().items()}  # NaN compares equal as text
    return m, env.channel_stats(), digest.hexdigest()


@pytest.mark.parametrize("name", ["learned_reassign", "gmp_paper_replan"])
def test_believing_in_a_perfect_link_changes_nothing(name):
    seed = 1_000_000
    honest, honest_stats, honest_digest = _play(make_team(name), "explore_20x30_lossy", seed)
    cheat, cheat_stats, cheat_digest = _play(
        believing_perfect_link(name), "explore_20x30_lossy", seed
    )
    assert honest["success"] == "True"
    assert cheat_digest == honest_digest  # every observation and action, bit for bit
    assert cheat == honest
    # The loss was real and the same for both: the env dropped the same packets.
    assert honest_stats.packets_lost > 0.2 * honest_stats.packets_sent
    assert cheat_stats == honest_stats


def test_the_lossy_link_costs_time_that_no_belief_recovers():
    """The same team on the same layout is slower on the lossy link than on a clean one: the
    cost the v1 cheat avoided is paid now, whatever the team believes."""
    seed = 1_000_000
    lossy, _, _ = _play(believing_perfect_link("learned_reassign"), "explore_20x30_lossy", seed)
    env = uav_swarm_v2.parallel_env("explore_20x30_lossy", comms_loss_prob=0.0, comms_latency_s=0.0)
    env.reset(seed=seed)
    clean_layout = env.brief.obstacles
    lossy_env = uav_swarm_v2.parallel_env("explore_20x30_lossy")
    lossy_env.reset(seed=seed)
    np.testing.assert_array_equal(clean_layout, lossy_env.brief.obstacles)  # the same world
    team = make_team("learned_reassign")
    clean_env_ov = {"comms_loss_prob": 0.0, "comms_latency_s": 0.0}
    env = uav_swarm_v2.parallel_env("explore_20x30_lossy", **env_overrides(team, clean_env_ov))
    obs, infos = env.reset(seed=seed)
    run = TeamRun(team, party_seeds(seed, list(obs), env.n))
    run.reset(env.brief, obs, infos)
    while env.agents:
        obs, _r, _te, _tr, infos = env.step(run.act({a: obs[a] for a in env.agents}, infos))
    clean = env.episode_metrics()
    assert lossy["success"] == "True" and clean["success"]
    assert float(lossy["time_s"]) > clean["time_s"]
