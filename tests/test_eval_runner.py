"""The episode runner: records from a fake env, and serial == process pool == Ray."""

import math
import types

import numpy as np
import pytest
from swarmzoo.baselines.protocol import Team
from swarmzoo.eval import runner
from swarmzoo.eval.metrics import EpisodeRecord


class FakeEnv:
    """A 1D 'mission': each agent walks by its action; success when everyone passed x = 3."""

    def __init__(self, scenario: str, **options) -> None:
        self.scenario, self.options = scenario, options
        self.unwrapped = self
        self.possible_agents = ["uav_0", "uav_1"]
        self.closed = False

    def reset(self, seed=None):
        self.rng = np.random.default_rng(seed)
        self.x = self.rng.uniform(0, 1, size=2)
        self.t = 0.0
        self.agents = list(self.possible_agents)
        self.brief = types.SimpleNamespace(agents=tuple(self.possible_agents), n_agents=2)
        return self._obs(), {a: {} for a in self.agents}

    def _obs(self):
        return {a: np.array([self.x[i]], dtype=np.float32) for i, a in enumerate(self.agents)}

    def step(self, actions):
        assert set(actions) == set(self.agents)
        for i, a in enumerate(self.possible_agents):
            if a in actions:
                self.x[i] += 0.1 * float(actions[a][0]) + 0.01 * self.rng.random()
        self.t += 0.1
        done = bool((self.x > 3).all())
        obs = self._obs()
        if done:
            self.agents = []
        infos = {a: {} for a in obs}
        z = {a: 0.0 for a in obs}
        return obs, z, {a: done for a in obs}, {a: False for a in obs}, infos

    def episode_metrics(self):
        ok = bool((self.x > 3).all())
        return {
            "success": ok,
            "time_s": self.t,
            "coverage": float(self.x.mean()),
            "time_to_find_s": math.nan,
            "path_length_m": float(self.x.sum()),
            "collisions": 0,
        }

    def close(self):
        self.closed = True


class FakeDrone:
    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)
        self.resets = 0

    def reset(self, brief, observation, info):
        self.resets += 1

    def act(self, observation, info):
        return np.array([self.rng.uniform(0.2, 1.0)], dtype=np.float32)


def fake_env(scenario, **options):
    return FakeEnv(scenario, **options)


def _fake_drone(agent, seed):
    return FakeDrone(seed)


def fake_policy(name):
    return Team(name, _fake_drone)


FAKE = {"env_factory": fake_env, "policy_factory": fake_policy, "compute_bound": False}


class Counter:
    def __init__(self):
        self.events = []

    def on_reset(self, env, policy):
        self.events.append("reset")

    def on_step(self, env, policy, infos):
        self.events.append("step")

    def on_end(self, env, policy, record):
        self.events.append(("end", record.steps))


def test_run_episode_record_fields_and_observer():
    obs = Counter()
    rec = runner.run_episode("fake", "line", 3, record=obs, **FAKE)
    assert isinstance(rec, EpisodeRecord)
    assert rec.success and rec.policy == "fake" and rec.scenario == "line" and rec.seed == 3
    assert rec.mission_time_s == pytest.approx(rec.steps * 0.1)
    assert rec.n_agents == 2 and rec.plan_cpu_ms >= 0.0
    assert obs.events[0] == "reset" and obs.events[-1] == ("end", rec.steps)
    assert obs.events.count("step") == rec.steps


def test_max_steps_cuts_an_episode_short_and_it_fails():
    rec = runner.run_episode("fake", "line", 3, max_steps=2, **FAKE)
    assert rec.steps == 2 and not rec.success and math.isnan(rec.mission_time_s)
    d = rec.to_dict()
    assert d["mission_time_s"] is None and d["gap"] is None
    assert EpisodeRecord.from_dict(d).identity() == rec.identity()
    with pytest.raises(ValueError, match="max_steps"):
        runner.run_episode("fake", "line", 3, max_steps=0, **FAKE)


def test_metric_field_lists_name_record_fields():
    from swarmzoo.eval import metrics

    fields = set(metrics.FIELD_NAMES)
    for names in (
        metrics.TIMING_FIELDS,
        metrics.KEY_FIELDS,
        metrics.SUCCESS_TIME_FIELDS,
        metrics.MEAN_FIELDS,
        metrics.OPTIONAL_FIELDS,
        metrics.EPISODE_FIELDS,
    ):
        assert set(names) <= fields, names
    # the per-episode columns: everything but the key and the timings
    assert set(metrics.EPISODE_FIELDS) == fields - {"policy", "scenario", "plan_cpu_ms", "wall_s"}
    # a record written before the optional fields existed still loads
    rec = runner.run_episode("fake", "line", 3, **FAKE)
    old = {k: v for k, v in rec.to_dict().items() if k not in metrics.OPTIONAL_FIELDS}
    assert metrics.EpisodeRecord.from_dict(old).seed == 3
    agg = metrics.aggregate([rec])
    assert set(metrics.SUCCESS_TIME_FIELDS) | set(metrics.MEAN_FIELDS) <= set(agg)


def test_serial_equals_process_pool_and_is_sorted():
    seeds = [5, 1, 3]
    serial = runner.run_many("fake", "line", seeds, workers=1, progress=False, **FAKE)
    pooled = runner.run_many(
        "fake", "line", seeds, workers=2, progress=False, mp_context="fork", **FAKE
    )
    assert [r.seed for r in serial] == [1, 3, 5]
    assert [r.identity() for r in serial] == [r.identity() for r in pooled]
    # Different seeds really give different episodes.
    assert len({r.steps for r in serial} | {r.coverage for r in serial}) > 1
    with pytest.raises(ValueError, match="workers"):
        runner.run_many("fake", "line", seeds, workers=0, progress=False, **FAKE)
    with pytest.raises(ValueError, match="seeds"):
        runner.run_many("fake", "line", [], progress=False, **FAKE)


# ---- the real env and registry -----------------------------------------------------------------

REAL_SEEDS = [11, 12]
REAL = {"max_steps": 60, "progress": False}


def _real_serial():
    return runner.run_many("random", "find_target_9x10", REAL_SEEDS, workers=1, **REAL)


def test_real_env_serial_equals_two_spawned_workers():
    serial = _real_serial()
    pooled = runner.run_many("random", "find_target_9x10", REAL_SEEDS, workers=2, **REAL)
    assert [r.identity() for r in serial] == [r.identity() for r in pooled]
    assert all(r.steps <= 60 and r.n_agents == 2 for r in serial)
    # Lower bound computed for Find Target and positive (target outside everyone's range).
    assert all(r.lower_bound_s > 0 for r in serial)


@pytest.mark.slow
def test_real_env_ray_local_matches_serial():
    ray = pytest.importorskip("ray")
    serial = _real_serial()
    started = False
    if not ray.is_initialized():
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
        started = True
    try:
        remote = runner.run_many("random", "find_target_9x10", REAL_SEEDS, ray="auto", **REAL)
    finally:
        if started:
            ray.shutdown()
    assert [r.identity() for r in remote] == [r.identity() for r in serial]


def test_batch_reports_errors_per_episode():
    specs = [
        runner.EpisodeSpec("random", "find_target_9x10", 1, max_steps=5),
        runner.EpisodeSpec("no_such_policy", "find_target_9x10", 1, max_steps=5),
    ]
    out = runner.run_batch(specs, workers=1, progress=False, errors="return")
    assert isinstance(out[0], EpisodeRecord)
    assert isinstance(out[1], runner.EpisodeError) and "no_such_policy" in out[1].message
    with pytest.raises(ValueError, match="no_such_policy"):
        runner.run_batch(specs, workers=1, progress=False)
