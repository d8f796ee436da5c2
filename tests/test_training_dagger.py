"""DAgger for the learned controller: the policy's own states, labelled by the scripted expert,
aggregated into the imitation data set; its settings come from the YAML."""

from __future__ import annotations

import numpy as np
import pytest
from swarmzoo.baselines.learned_features import controller_layout
from swarmzoo.envs.seeding import draw_train_seed
from swarmzoo.planners.flight_controller import PathFollower
from swarmzoo.training.controller_env import (
    _near_mate_weights,
    expert_action,
    make_env,
    pretrain,
)
from swarmzoo.training.dagger import (
    DAGGER_KEYS,
    collect_on_policy,
    dagger_env_cfg,
    policy_actor,
    run_dagger,
)
from swarmzoo.training.runs import load_hyperparams

#: A crowded configuration: 16 drones in one edge row 1.25 m apart, as in explore_swarm_64.
CROWD = {
    "scenarios": ["explore_20x30"],
    "n_agents": 16,
    "takeoff_layouts": ["edge"],
    "episode_steps": 40,
    "mate_goal_prob": 0.2,
    "hold_prob": 0.3,
}


def _hover(X: np.ndarray) -> np.ndarray:
    """A 'policy' that never moves: its states are nothing like the expert's own."""
    return np.zeros((len(X), 4), np.float32)


def _near(env_cfg: dict, X: np.ndarray) -> np.ndarray:
    lay = make_env(env_cfg, env_cfg["scenarios"][0]).layout
    return _near_mate_weights(X, lay.n_lidar_rays, lay.n_teammates, 1.5, 2.0) > 1.0


@pytest.mark.parametrize("expert", [None, load_hyperparams("controller")["bc"]["expert"]])
def test_labels_are_the_experts_actions_on_the_states_the_policy_visits(expert):
    X, Y, R = collect_on_policy(_hover, CROWD, 200, seed=7, noise=0.0, expert=expert)
    assert X.shape == (200, len(X[0])) and Y.shape == (200, 4) and R.shape == (200,)
    # Replay the same episode with the same executed actions (hovering) and ask a fresh expert
    # on every visited state: the features and the labels are those.
    env = make_env(CROWD, "explore_20x30")
    obs, _ = env.reset(seed=draw_train_seed(np.random.default_rng(7)))
    fol = {a: PathFollower(env.brief, **(expert or {})) for a in env.agents}
    seen = {a: env._trackers[a] for a in env.agents}
    xs, ys = [], []
    while env.agents and len(xs) < 200:
        for a in list(env.agents):
            if env._trackers[a] is not seen[a]:
                fol[a].reset()
                seen[a] = env._trackers[a]
            xs.append(obs[a])
            ys.append(expert_action(env, a, fol[a]))
        obs, *_ = env.step({a: np.zeros(4, np.float32) for a in env.agents})
    np.testing.assert_array_equal(X, np.asarray(xs[:200], np.float32))
    np.testing.assert_array_equal(Y, np.asarray(ys[:200], np.float32))
    # The labels are the expert's, not the executed (zero) actions: the expert wants to fly.
    assert np.mean(np.hypot(Y[:, 0], Y[:, 1])) > 0.3
    # and the policy's states are not the expert's: the hovering drones made no progress.
    lay = env.layout
    vel = X[:, controller_layout(lay.n_lidar_rays, lay.n_teammates)["vel_xy"]]
    assert np.max(np.abs(vel)) < 0.05


def test_same_seed_same_samples_other_seed_others():
    a = collect_on_policy(_hover, CROWD, 100, seed=[0, 1], noise=0.2)
    b = collect_on_policy(_hover, CROWD, 100, seed=[0, 1], noise=0.2)
    c = collect_on_policy(_hover, CROWD, 100, seed=[0, 2], noise=0.2)
    for u, v in zip(a, b):
        np.testing.assert_array_equal(u, v)
    assert not np.array_equal(a[0], c[0])


def test_aggregate_holds_the_bc_data_and_the_policy_visited_crowded_states():
    from stable_baselines3 import PPO
    from swarmzoo.training.controller_env import make_vec_env

    venv = make_vec_env(CROWD, 1, 0)
    model = PPO("MlpPolicy", venv, seed=0, device="cpu", n_steps=16, batch_size=16)
    X0 = np.zeros((5, venv.observation_space.shape[0]), np.float32)
    bc = (X0, np.zeros((5, 4), np.float32), np.zeros(5, np.float32), np.ones(5, np.float32))
    calls = []

    def refit(data, epochs, r):
        calls.append((len(data[0]), epochs, r))
        return {"action_mse": 0.0}

    def weights(x):
        return np.where(_near(CROWD, x), 3.0, 1.0).astype(np.float32)

    (X, Y, R, W), log = run_dagger(
        model.policy,
        CROWD,
        bc,
        refit,
        weights,
        seed=3,
        rounds=2,
        samples=150,
        epochs=4,
        noise=0.0,
        weight=2.0,
    )
    venv.close()
    assert len(X) == len(Y) == len(R) == len(W) == 5 + 2 * 150
    assert calls == [(155, 4, 0), (305, 4, 1)]  # refit on the growing aggregate, every round
    np.testing.assert_array_equal(X[:5], X0)  # the demonstrations stay in
    # Round 0's samples are exactly the (untrained) policy's states at its seed.
    act = policy_actor(model.policy)
    x0, y0, _ = collect_on_policy(act, CROWD, 150, [3, 1], noise=0.0)
    np.testing.assert_array_equal(X[5:155], x0)
    np.testing.assert_array_equal(Y[5:155], y0)
    # Crowded: a teammate within 1.5 m in most of them (a row 1.25 m apart), weighted x2 x3.
    near = _near(CROWD, X[5:])
    assert near.mean() > 0.5
    np.testing.assert_array_equal(W[5:], np.where(near, 6.0, 2.0).astype(np.float32))
    assert [s["round"] for s in log] == [0, 1] and log[0]["round_samples"] == 150


def test_dagger_env_overrides_merge_and_unknown_keys_fail():
    base = {"scenarios": ["random"], "n_agents": [2, 16], "rewards": {"progress": 1.0}}
    cfg = dagger_env_cfg(base, {"n_agents": [8, 16], "lane_goal_prob": 0.2})
    assert cfg["n_agents"] == [8, 16] and cfg["lane_goal_prob"] == 0.2
    assert base["n_agents"] == [2, 16]  # the training env section is left as it was
    with pytest.raises(ValueError, match="unknown key"):
        dagger_env_cfg(base, {"n_agent": 4})


def test_shipped_section_runs_dagger_rounds_from_the_yaml():
    hp = load_hyperparams("controller")
    dg = hp["bc"]["dagger"]
    assert set(dg) <= set(DAGGER_KEYS)
    assert dg["rounds"] >= 1 and dg["samples"] >= 1000
    cfg = dagger_env_cfg(hp["env"], dg.get("env"))
    env = make_env(cfg, cfg["scenarios"][0])
    assert env.n_agents_range[1] == 16  # crowded rollouts: up to 16 drones
    # and whole missions: 16 drones leaving an edge row, explore_swarm_64, clustered homes
    scen = {m["scenario"]: m for m in dg["missions"]}
    assert dg["mission_samples"] >= 1000
    assert scen["explore_20x30"]["n_agents"] == 16 and "explore_swarm_64" in scen
    assert "find_target_20x20_clustered" in scen
    # the labelling expert brakes away from poles earlier than the AMP's follower (0.55 m)
    assert hp["bc"]["expert"]["safety_m"] > PathFollower(_brief()).safety_m
    # A CLI override reaches the section (swarmzoo-train --hyperparams / overrides).
    hp2 = load_hyperparams("controller", overrides={"bc": {"dagger": {"rounds": 0}}})
    assert hp2["bc"]["dagger"]["rounds"] == 0


def _brief():
    env = make_env(CROWD, "explore_20x30")
    env.reset(seed=0)
    return env.brief


def test_pretrain_runs_the_configured_rounds_and_rejects_unknown_keys():
    from stable_baselines3 import PPO
    from swarmzoo.training.controller_env import make_vec_env

    cfg = dict(CROWD, n_agents=4, episode_steps=20)
    venv = make_vec_env(cfg, 1, 0)
    model = PPO("MlpPolicy", venv, seed=0, device="cpu", n_steps=16, batch_size=16)
    dg = {"rounds": 2, "samples": 60, "epochs": 1, "noise": 0.0, "env": {"n_agents": 6}}
    stats = pretrain(model, cfg, 0, samples=80, epochs=1, dagger=dg)
    assert stats["samples"] == 80 and stats["aggregate_samples"] == 80 + 2 * 60
    assert [s["round"] for s in stats["dagger"]] == [0, 1]
    with pytest.raises(ValueError, match="unknown keys"):
        pretrain(model, cfg, 0, samples=10, epochs=1, dagger={"round": 1})
    with pytest.raises(ValueError, match=r"controller.bc.expert: unknown keys \['kpos'\]"):
        pretrain(model, cfg, 0, samples=10, epochs=1, expert={"safety_m": 0.75, "kpos": 2.5})
    venv.close()


def test_mission_controller_sees_the_shipped_features_and_records_the_experts_command():
    from swarmzoo.baselines.learned import LearnedMoveController
    from swarmzoo.baselines.learned_features import heading_to_world
    from swarmzoo.envs import uav_swarm_v2
    from swarmzoo.training.dagger import _RecordingController

    env = uav_swarm_v2.parallel_env("explore_20x30", n_agents=4)
    obs, _ = env.reset(seed=11)
    b, L = env.brief, env.obs_layout
    a = b.agents[0]
    seen = []

    def act(X):
        seen.append(X.copy())
        return np.full((len(X), 4), 0.25, np.float32)

    sink = []
    rec = _RecordingController(b, act, sink, np.random.default_rng(0), 0.0)
    ref = LearnedMoveController(b)  # the shipped controller's features, for comparison
    feats = []
    ref.actor = type("Spy", (), {"act": lambda self, f: feats.append(f) or np.zeros(4)})()
    expert = PathFollower(b)
    start = L.get(obs[a], "pos")[:2].astype(np.float64)
    path = np.array([start, start + [3.0, 4.0], start + [6.0, 4.0]])
    goal = np.array([*path[-1], b.cruise_altitude_m])
    for _ in range(5):
        cmd = rec.command(obs[a], L, goal, None, path=path)
        ref.command(obs[a], L, goal, None, path=path)
        w = expert.command(obs[a], L, goal, None, path=path)
        yaw = float(L.get(obs[a], "yaw")[0])
        c, s = np.cos(yaw), np.sin(yaw)
        np.testing.assert_allclose(
            sink[-1][1], [c * w[0] + s * w[1], -s * w[0] + c * w[1], w[2], w[3]], atol=1e-6
        )
        np.testing.assert_array_equal(sink[-1][0], feats[-1])  # what the policy sees in eval
        np.testing.assert_array_equal(seen[-1][0], feats[-1])
        np.testing.assert_allclose(cmd, heading_to_world(np.full(4, 0.25, np.float32), yaw))
        obs, *_ = env.step({x: np.array([0.0, 0.0, 1.0, 0.0], np.float32) for x in env.live_drones})
    assert len(sink) == 5
    env.close()


def test_mission_rollouts_collect_crowded_states_reproducibly():
    from swarmzoo.training.dagger import collect_missions

    missions = [{"scenario": "explore_20x30", "n_agents": 16}]
    fake = policy_actor_from_expert_like()
    X, Y = collect_missions(fake, missions, 400, seed=[0, 1], noise=0.0, max_steps=200)
    X2, Y2 = collect_missions(fake, missions, 400, seed=[0, 1], noise=0.0, max_steps=200)
    assert X.shape[0] == Y.shape[0] == 400
    np.testing.assert_array_equal(X, X2)
    np.testing.assert_array_equal(Y, Y2)
    cfg = dict(CROWD)
    assert _near(cfg, X).mean() > 0.5  # 16 drones leaving a row 1.25 m apart
    assert np.mean(np.hypot(Y[:, 0], Y[:, 1])) > 0.2  # the expert flies them out


def policy_actor_from_expert_like():
    """A stand-in policy for mission rollouts: fly along the waypoint direction, slowly."""
    lay = controller_layout(16, 3)  # only the leading waypoint fields are read

    def act(X):
        d = X[:, lay["wp_dir"]]
        return np.concatenate([0.4 * d, np.zeros((len(X), 2))], axis=1).astype(np.float32)

    return act


def _tiny_section(tmp_path, **top):
    """The shipped controller section, shrunk to seconds (same keys, same code paths)."""
    import yaml

    hp = load_hyperparams("controller")
    hp.update(n_envs=1, **top)
    hp["env"].update(scenarios=["find_target_9x10"], n_agents=3, episode_steps=30)
    hp["bc"].update(samples=300, epochs=1)
    hp["bc"]["dagger"].update(
        rounds=1,
        samples=100,
        epochs=1,
        env={"n_agents": 4},
        mission_samples=100,
        missions=[{"scenario": "find_target_9x10"}],
        mission_max_steps=60,
    )
    hp["ppo"].update(n_steps=16, batch_size=16)
    path = tmp_path / "hp.yaml"
    path.write_text(yaml.safe_dump({"controller": hp}))
    return path


def test_total_timesteps_zero_ships_the_warm_start_alone_and_reproducibly(tmp_path):
    import json
    import zipfile

    from swarmzoo.training.runs import train

    path = _tiny_section(tmp_path, total_timesteps=0)
    outs = []
    for i in range(2):
        out = tmp_path / f"ck{i}.zip"
        res = train(
            "controller",
            None,
            tmp_path / f"run{i}",
            seed=5,
            out=out,
            hyperparams_path=path,
            progress=False,
        )
        assert res.timesteps == 0  # no PPO update
        meta = json.loads(out.with_suffix(".json").read_text())
        assert meta["trained_timesteps"] == 0 and meta["hyperparams"]["total_timesteps"] == 0
        bc = json.loads((tmp_path / f"run{i}" / "bc.json").read_text())
        assert bc["aggregate_samples"] == 300 + 100 + 100 and len(bc["dagger"]) == 1
        outs.append(out)
    with zipfile.ZipFile(outs[0]) as a, zipfile.ZipFile(outs[1]) as b:
        assert a.read("policy.pth") == b.read("policy.pth")  # same seed, same weights
    # and what ships plays as the baseline's controller
    from swarmzoo.baselines.learned import make_gmp_learned_controller
    from swarmzoo.training.team_episode import run_team_episode

    team = make_gmp_learned_controller(checkpoint=outs[0])
    assert run_team_episode(team, "find_target_9x10", 0, max_steps=30).steps == 30
    # 0 steps without a warm start is refused (nothing would be trained)
    with pytest.raises(ValueError, match="timesteps"):
        train(
            "controller",
            0,
            tmp_path / "run_x",
            seed=5,
            hyperparams_path=path,
            overrides={"bc": None},
            progress=False,
        )
