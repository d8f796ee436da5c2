"""The reassignment training env runs the evaluation team's parties: the learner's decisions are
the station's, and the episode it measures is the one the team flies at evaluation."""

from __future__ import annotations

import numpy as np
import pytest
from swarmzoo.baselines.learned_reassign import reassign_team, teacher_choice
from swarmzoo.envs.channel import STATION
from swarmzoo.envs.seeding import draw_train_seed
from swarmzoo.training.reassign_env import ReassignEnv
from swarmzoo.training.team_episode import run_team_episode


def _teacher_episode(env: ReassignEnv, seed: int):
    obs, _ = env.reset(seed=seed)
    decisions, ret = [], 0.0
    while True:
        a = teacher_choice(obs, env.action_masks())
        decisions.append(a)
        obs, r, term, trunc, info = env.step(a)
        ret += r
        if term or trunc:
            return decisions, ret, info


@pytest.mark.parametrize(
    ("scenario", "key"),
    [("find_target_9x10_random_target", "time_to_find_s"), ("explore_20x30", "mission_time_s")],
)
def test_teacher_decisions_fly_the_teacher_teams_episode(scenario, key):
    env = ReassignEnv(scenarios=[scenario], time_scale_s=10.0)
    decisions, ret, info = _teacher_episode(env, 5)
    assert len(decisions) >= 2 and info["is_success"]
    # the parties: the station's ReassignStation makes the decisions, the drones fly AMPs
    assert set(env.run.parties) == {*env.brief.agents, STATION}
    assert env.station.gmp.decisions == len(decisions)
    assert env.brief.comms.packets  # the team's byte packets
    # the same team with the teacher as its chooser, flown as evaluation flies it
    seen = []

    def spy(f, m):
        seen.append(teacher_choice(f, m))
        return seen[-1]

    team = reassign_team("learned_reassign_ppo", chooser=spy)
    ep_seed = draw_train_seed(np.random.default_rng(5))
    ref = run_team_episode(team, scenario, ep_seed).metrics
    got = info[key]
    want = ref["time_to_find_s"] if key == "time_to_find_s" else ref["time_s"]
    assert got == pytest.approx(want, abs=1e-9) and seen[: len(decisions)] == decisions
    # the return is minus the measured time, in units of time_scale_s
    assert ret == pytest.approx(-got / 10.0, abs=1e-6)
