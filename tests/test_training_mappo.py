"""MAPPO on the batched core (`swarmzoo.training.mappo`) and the ``mappo_e2e`` policy.

The integrity property first: the actor cannot read the critic's global state (changing every
critic input leaves the action unchanged), and the evaluation policy builds the actor's input
from the drone's own observation and brief alone.
"""

import numpy as np
import pytest
import torch as th
from swarmzoo.baselines.e2e_features import TIME_SCALE_S, e2e_features, e2e_layout
from swarmzoo.baselines.learned import CONTROLLER_CHECKPOINT
from swarmzoo.baselines.learned_actor import TorchActor
from swarmzoo.baselines.mappo_e2e import CHECKPOINTS, make_mappo_e2e
from swarmzoo.baselines.team_run import TeamRun, party_seeds
from swarmzoo.envs import uav_swarm_v2
from swarmzoo.eval.runner import run_episode
from swarmzoo.training.checkpoints import load_checkpoint
from swarmzoo.training.mappo import CriticInputVecEnv, make_vec_env
from swarmzoo.training.runs import train

TINY = {"n_envs": 2, "total_timesteps": 256, "checkpoint_every": 10**9}
TINY_PPO = {"n_steps": 16, "batch_size": 64, "n_epochs": 2}


def _tiny(scenario_steps: int = 60) -> dict:
    return TINY | {
        "ppo": TINY_PPO,
        "env": {"overrides": {"max_steps": scenario_steps}},
    }


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("mappo")
    res = train(
        "mappo_explore",
        run_dir=d / "run",
        seed=3,
        overrides=_tiny(),
        progress=False,
        out=d / "mappo_explore.zip",
    )
    return res, d / "mappo_explore.zip"


def test_rows_are_actor_features_then_scaled_state_then_drone_index():
    vec = make_vec_env({"scenario": "explore_20x30", "overrides": {"max_steps": 40}}, 3, seed=1)
    rows = vec.reset()
    venv, n, A = vec.venv, vec.n, vec.actor_dim
    assert rows.shape == (3 * n, A + venv.state_dim + n)
    obs = venv._last_obs.reshape(3 * n, -1)
    home = np.concatenate([venv.brief(b).takeoff_points for b in range(3)])
    want = e2e_features(obs, home, venv.brief(0), venv.obs_layout)
    np.testing.assert_array_equal(rows[:, :A], want)
    state = np.repeat(venv.state(), n, axis=0)
    crit = rows[:, A : A + venv.state_dim]
    np.testing.assert_allclose(crit * vec._state_scale, state, rtol=1e-6, atol=1e-6)
    np.testing.assert_array_equal(rows[:, -n:], np.tile(np.eye(n), (3, 1)))
    # the home feature points from the drone to its own takeoff point (zero at take-off)
    lay = e2e_layout(venv.obs_layout)
    np.testing.assert_allclose(rows[:, lay["home"]], 0.0, atol=1e-6)
    assert rows[0, lay["elapsed"]][0] == pytest.approx(0.0)


def test_terminal_rows_carry_the_finished_episode_state():
    vec = make_vec_env({"scenario": "explore_20x30", "overrides": {"max_steps": 12}}, 2, seed=2)
    vec.reset()
    act = np.zeros((vec.num_envs, 4), np.float32)
    act[:, 2] = 1.0  # climb: nobody crashes, both worlds reach the step limit together
    for _ in range(12):
        vec.step_async(act)
        rows, _, dones, infos = vec.step_wait()
    assert dones.all()
    info = vec.last_info
    assert info["ended"].all()
    A, S = vec.actor_dim, vec.venv.state_dim
    for r, inf in enumerate(infos):
        term = inf["terminal_observation"]
        b = r // vec.n
        np.testing.assert_allclose(
            term[A : A + S] * vec._state_scale, info["final_state"][b], rtol=1e-6, atol=1e-6
        )
        # the final clock is the step limit's; the new episode's rows start again at 0
        assert term[e2e_layout(vec.layout)["elapsed"]][0] == pytest.approx(1.2 / TIME_SCALE_S)
    assert np.all(rows[:, e2e_layout(vec.layout)["elapsed"]] == 0.0)
    assert len(vec.finished) == 2 and all(f["time_s"] == pytest.approx(1.2) for f in vec.finished)


def test_actor_cannot_read_the_critic_inputs(tiny_run):
    res, _ = tiny_run
    pol = res.model.policy
    vec = make_vec_env({"scenario": "explore_20x30", "overrides": {"max_steps": 40}}, 2, seed=5)
    rows = th.as_tensor(vec.reset())
    other = rows.clone()
    other[:, vec.actor_dim :] = th.randn_like(other[:, vec.actor_dim :]) * 3.0
    with th.no_grad():
        a1 = pol.get_distribution(rows).distribution.mean
        a2 = pol.get_distribution(other).distribution.mean
        v1, v2 = pol.predict_values(rows), pol.predict_values(other)
    assert th.equal(a1, a2)
    assert not th.allclose(v1, v2)  # the critic does read them


def test_torch_actor_matches_sb3_and_checkpoint_reloads(tiny_run):
    res, path = tiny_run
    vec = make_vec_env({"scenario": "explore_20x30", "overrides": {"max_steps": 40}}, 2, seed=6)
    rows = vec.reset()
    sb3, _ = res.model.predict(rows, deterministic=True)
    actor = TorchActor.load(path, vec.actor_dim, "box", 4, actor_prefix=True)
    np.testing.assert_allclose(actor.act(rows[:, : vec.actor_dim]), sb3, atol=1e-5)
    model = load_checkpoint(path, "mappo", vec.observation_space, vec.action_space)
    for k, v in res.model.policy.state_dict().items():
        assert th.equal(model.policy.state_dict()[k], v), k


def test_same_seed_same_checkpoint_bytes(tiny_run, tmp_path):
    res, _ = tiny_run
    again = train(
        "mappo_explore", run_dir=tmp_path / "run", seed=3, overrides=_tiny(), progress=False
    )
    assert again.final_path.read_bytes() == res.final_path.read_bytes()
    assert again.timesteps == res.timesteps == 2 * 6 * 16 * 2  # whole rollouts: 2 of them


def test_mappo_e2e_flies_an_episode_from_a_checkpoint(tiny_run):
    _, path = tiny_run

    def factory(name):
        return make_mappo_e2e(checkpoints={"explore": path})

    rec = run_episode("mappo_e2e", "explore_20x30", 7, max_steps=30, policy_factory=factory)
    again = run_episode("mappo_e2e", "explore_20x30", 7, max_steps=30, policy_factory=factory)
    assert rec.steps == 30 and rec.n_agents == 6
    assert rec.path_length_m == again.path_length_m and rec.coverage == again.coverage


def test_mappo_e2e_reads_only_observation_and_brief(tiny_run):
    """The policy's inputs are the documented features; an info dict full of judge state
    changes nothing."""
    _, path = tiny_run
    env = uav_swarm_v2.parallel_env("explore_20x30")
    obs, infos = env.reset(seed=11)
    pol = TeamRun(make_mappo_e2e(checkpoints={"explore": path}), party_seeds(11, list(obs), 6))
    pol.reset(env.brief, obs, infos)
    a1 = pol.act(obs, infos)
    poisoned = {a: {"coverage": 0.99, "state": env.state(), "target": [1, 2, 3]} for a in obs}
    a2 = pol.act(obs, poisoned)
    assert set(a1) == set(obs) and len(env.live_drones) == 6
    for a in obs:
        np.testing.assert_array_equal(a1[a], a2[a])


def test_bad_checkpoints_and_keys_are_named(tmp_path):
    with pytest.raises(ValueError, match="checkpoints key 'patrol'"):
        make_mappo_e2e(checkpoints={"patrol": CONTROLLER_CHECKPOINT})
    bad = tmp_path / "bad.zip"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="bad.zip"):
        make_mappo_e2e(checkpoints={"explore": bad})
    # a checkpoint of another kind (no centralised critic) is refused by name
    with pytest.raises(ValueError, match="actor_dim"):
        TorchActor.load(CONTROLLER_CHECKPOINT, 48, "box", 4, actor_prefix=True)


def test_env_section_is_checked():
    with pytest.raises(ValueError, match="unknown keys \\['scenarios'\\]"):
        make_vec_env({"scenario": "explore_20x30", "scenarios": ["x"]}, 2, seed=0)
    with pytest.raises(ValueError, match="training seed range"):
        make_vec_env({"scenario": "explore_20x30"}, 2, seed=10**6)


@pytest.mark.parametrize(
    ("mission", "scenario"), [("explore", "explore_20x30"), ("find_target", "find_target_20x20")]
)
def test_shipped_actors_fly(mission, scenario):
    """The shipped actors load and take the swarm up and away (60 steps = 6 s)."""
    lay = uav_swarm_v2.parallel_env(scenario).obs_layout
    actor = TorchActor.load(CHECKPOINTS[mission], e2e_layout(lay).size, "box", 4, actor_prefix=True)
    assert actor.obs_dim == e2e_layout(lay).size
    rec = run_episode("mappo_e2e", scenario, 1_000_000, max_steps=60)
    assert rec.path_length_m > 1.0 * rec.n_agents and rec.drones_lost == 0


def test_vec_env_type():
    vec = make_vec_env({"scenario": "find_target_20x20"}, 2, seed=0)
    assert isinstance(vec, CriticInputVecEnv) and vec.n == 4


def test_a_shorter_run_has_the_weights_of_a_longer_runs_checkpoint(tmp_path):
    """Nothing in training depends on the requested total (constant schedules), so a run of k
    rollouts ends with the weights a longer run holds while it collects rollout k + 1: the
    shipped MAPPO checkpoints were cut from their runs' periodic checkpoints this way."""
    rollout = 2 * 6 * 16  # worlds x drones x n_steps
    longer = train(
        "mappo_explore",
        run_dir=tmp_path / "long",
        seed=4,
        overrides=_tiny() | {"total_timesteps": 3 * rollout, "checkpoint_every": rollout + 12},
        progress=False,
    )
    mid = tmp_path / "long" / "checkpoints" / f"step_{rollout + 12}.zip"
    assert mid.exists() and longer.timesteps == 3 * rollout
    shorter = train(
        "mappo_explore",
        run_dir=tmp_path / "short",
        seed=4,
        overrides=_tiny() | {"total_timesteps": rollout},
        progress=False,
    )
    vec = make_vec_env({"scenario": "explore_20x30"}, 2, seed=0)
    cut = load_checkpoint(mid, "mappo", vec.observation_space, vec.action_space)
    final = shorter.model.policy.state_dict()
    assert set(final) == set(cut.policy.state_dict())
    for k, v in cut.policy.state_dict().items():
        assert th.equal(final[k], v), k
    # ... and not those of the longer run's end (it trained on)
    assert not all(th.equal(final[k], v) for k, v in longer.model.policy.state_dict().items())
