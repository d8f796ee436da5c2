"""Imitation warm start of the learned controller: behaviour cloning of the scripted follower.

`pretrain` (the ``controller`` trainer's warm start, ``swarmzoo-train controller``; reached as
``swarmzoo.training.controller_env.pretrain``) clones the scripted `PathFollower` on the
states it visits itself in `swarmzoo.training.controller_env.ControllerEnv` (its actions plus
noise, `collect_demonstrations`), weighting the rare states near a teammate or an obstacle,
then runs the DAgger rounds of `swarmzoo.training.dagger` on top. The names stay importable
from ``swarmzoo.training.controller_env``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from swarmzoo.baselines.learned_features import controller_layout, world_to_heading
from swarmzoo.envs.seeding import draw_train_seed
from swarmzoo.training.imitation import discounted_returns, fit

if TYPE_CHECKING:
    from swarmzoo.training.controller_env import ControllerEnv


def expert_action(env: ControllerEnv, agent: str, follower: Any) -> np.ndarray:
    """The scripted `PathFollower`'s command for ``agent``, in the heading frame."""
    raw, tr = env._raw[agent], env._trackers[agent]
    goal = np.array([tr.goal[0], tr.goal[1], env.brief.cruise_altitude_m])
    w = follower.command(raw, env.layout, goal, None, path=tr.path)
    yaw = float(env.layout.get(raw, "yaw")[0])
    return world_to_heading(w, math.cos(yaw), math.sin(yaw))


def collect_demonstrations(
    env_cfg: dict[str, Any],
    n_samples: int,
    seed: int,
    noise: float = 0.3,
    gamma: float = 0.99,
    expert: dict[str, Any] | None = None,
):
    """``(features, expert actions, discounted returns)`` from the scripted follower
    (`PathFollower` with the keyword arguments ``expert``; its defaults are the AMP's).

    The executed action is the expert's plus Gaussian noise (so states off the expert's own
    trajectories are visited, as in DAgger); the label is always the expert's action.
    """
    from swarmzoo.planners.flight_controller import PathFollower
    from swarmzoo.training.controller_env import make_env

    rng = np.random.default_rng(seed)
    scen = list(env_cfg.get("scenarios", ["random"]))
    X, Y, R = [], [], []
    ep = 0
    while len(X) < n_samples:
        env = make_env(env_cfg, scen[ep % len(scen)])
        obs, _ = env.reset(seed=draw_train_seed(rng))
        ep += 1
        fol = {a: PathFollower(env.brief, **(expert or {})) for a in env.agents}
        seen_tr = {a: env._trackers[a] for a in env.agents}
        traj: dict[str, list[int]] = {a: [] for a in env.agents}
        rews: dict[str, list[float]] = {a: [] for a in env.agents}
        while env.agents:
            acts = {}
            for a in env.agents:
                if env._trackers[a] is not seen_tr[a]:  # new goal or hold: new path
                    fol[a].reset()
                    seen_tr[a] = env._trackers[a]
                y = expert_action(env, a, fol[a])
                traj[a].append(len(X))
                X.append(obs[a])
                Y.append(y)
                acts[a] = np.clip(y + rng.normal(0.0, noise, 4), -1, 1).astype(np.float32)
            obs, rew, _, _, _infos = env.step(acts)
            for a, r in rew.items():
                rews[a].append(r)
        episode_returns(R, len(X), traj, rews, gamma)
    return pack_samples(X, Y, R, n_samples)


def episode_returns(
    R: list[float], n_states: int, traj: dict[str, list[int]], rews: dict[str, list[float]], gamma
) -> None:
    """Extend ``R`` to ``n_states`` and write each drone's discounted returns at the indices
    ``traj[agent]`` of its states (``rews[agent]``: its rewards, in step order)."""
    R.extend([0.0] * (n_states - len(R)))
    for a, steps in traj.items():
        for idx, g in zip(reversed(steps), reversed(discounted_returns(rews[a], gamma))):
            R[idx] = g


def pack_samples(X: list, Y: list, R: list, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The first ``n`` (features, labels, returns) as float32 arrays."""
    n = int(n)
    return (
        np.asarray(X[:n], np.float32),
        np.asarray(Y[:n], np.float32),
        np.asarray(R[:n], np.float32),
    )


def _near_mate_weights(
    X: np.ndarray, layout_rays: int, n_mates: int, near_m: float, weight: float
) -> np.ndarray:
    """Sample weights: ``weight`` where a valid teammate is within ``near_m`` (rare, critical
    states), 1 elsewhere."""
    teammates = controller_layout(layout_rays, n_mates)["teammates"]
    mates = X[:, teammates].reshape(len(X), n_mates, 4)
    d = 4.0 * np.hypot(mates[..., 0], mates[..., 1])
    near = np.any((mates[..., 3] > 0.5) & (d < near_m), axis=1)
    return np.where(near, weight, 1.0).astype(np.float32)


def _near_obstacle_weights(
    X: np.ndarray, layout_rays: int, n_mates: int, near_m: float, weight: float, lidar_m: float
) -> np.ndarray:
    """Sample weights: ``weight`` where a lidar ray (range ``lidar_m``) is shorter than
    ``near_m`` (a pole, wall or drone close to the hull: rare, critical states), 1 elsewhere."""
    lidar = controller_layout(layout_rays, n_mates)["lidar"]
    near = np.min(X[:, lidar], axis=1) * lidar_m < near_m
    return np.where(near, weight, 1.0).astype(np.float32)


def pretrain(
    model: Any,
    env_cfg: dict[str, Any],
    seed: int,
    samples: int = 100000,
    epochs: int = 20,
    noise: float = 0.3,
    lr: float = 1e-3,
    batch_size: int = 1024,
    log_std: float = -1.5,
    near_mate_m: float = 1.5,
    near_mate_weight: float = 1.0,
    near_obstacle_m: float = 0.55,
    near_obstacle_weight: float = 1.0,
    expert: dict[str, Any] | None = None,
    dagger: dict[str, Any] | None = None,
    on_round: Any = None,
) -> dict[str, Any]:
    """Behaviour-clone the scripted follower into ``model``'s actor (and fit its critic to the
    demonstrations' returns), then run the ``dagger`` rounds (`swarmzoo.training.dagger`: the
    policy's own states labelled by the follower, aggregated and refitted), then set the
    policy's log-std to ``log_std`` for fine-tuning. Samples with a teammate within
    ``near_mate_m`` weigh ``near_mate_weight`` in the loss, and (times) those with a lidar ray
    shorter than ``near_obstacle_m`` ``near_obstacle_weight``. ``expert``: keyword arguments of
    the labelling `PathFollower` (e.g. ``safety_m``: the lidar range under which it brakes
    away from a hit; ``k_pos``: its gain on the distance left near the goal; default the AMP's
    own follower). ``on_round(r, data)`` is called after each DAgger round."""
    import inspect

    import torch as th
    from swarmzoo.planners.flight_controller import PathFollower
    from swarmzoo.training.controller_env import make_env
    from swarmzoo.training.dagger import DAGGER_KEYS, run_dagger

    allowed = sorted(set(inspect.signature(PathFollower.__init__).parameters) - {"self", "brief"})
    bad = sorted(set(expert or {}) - set(allowed))
    if bad:
        raise ValueError(f"controller.bc.expert: unknown keys {bad}; PathFollower takes {allowed}")
    dagger = dict(dagger or {})
    unknown = sorted(set(dagger) - set(DAGGER_KEYS))
    if unknown:
        raise ValueError(f"controller.bc.dagger: unknown keys {unknown}; allowed {DAGGER_KEYS}")
    X, Y, R = collect_demonstrations(env_cfg, samples, seed, noise, model.gamma, expert)
    env0 = make_env(env_cfg, next(iter(env_cfg.get("scenarios", ["random"]))))
    env0.reset(seed=0)  # for the brief (lidar range); its own generator, nothing else drawn
    lay, lidar_m = env0.layout, float(env0.brief.lidar_range_m)
    env0.close()

    def weights(x: np.ndarray) -> np.ndarray:
        w = _near_mate_weights(x, lay.n_lidar_rays, lay.n_teammates, near_mate_m, near_mate_weight)
        return w * _near_obstacle_weights(
            x, lay.n_lidar_rays, lay.n_teammates, near_obstacle_m, near_obstacle_weight, lidar_m
        )

    W = weights(X)
    pol = model.policy

    def refit(data: tuple, n_epochs: int, fit_seed: int) -> dict[str, float]:
        xs, ys = th.as_tensor(data[0]), th.as_tensor(data[1])
        rs, ws = th.as_tensor(data[2])[:, None], th.as_tensor(data[3])[:, None]

        def batch_loss(idx):
            feats = pol.extract_features(xs[idx])
            lat_pi, lat_vf = pol.mlp_extractor(feats)
            loss_a = th.mean(ws[idx] * (pol.action_net(lat_pi) - ys[idx]) ** 2)
            # samples without a return (mission DAgger: NaN) are left out of the critic's loss
            has_r = ~th.isnan(rs[idx])
            err_v = th.where(has_r, pol.value_net(lat_vf) - th.nan_to_num(rs[idx]), 0.0)
            loss_v = th.sum(err_v**2) / th.clamp(has_r.sum(), min=1)
            return loss_a + 0.1 * loss_v, {
                "action_mse": float(loss_a.detach()) * len(idx),
                "value_mse": float(loss_v.detach()) * len(idx),
            }

        pol.set_training_mode(True)
        return fit(pol, len(xs), batch_loss, n_epochs, lr, batch_size, fit_seed)

    stats: dict[str, Any] = refit((X, Y, R, W), epochs, seed)
    stats["samples"] = len(X)
    stats["near_mate_fraction"] = float(np.mean(W > 1.0))
    if dagger.get("rounds", 0):
        data, log = run_dagger(
            pol,
            env_cfg,
            (X, Y, R, W),
            lambda d, e, r: refit(d, e, seed + 1 + r),
            weights,
            seed,
            gamma=model.gamma,
            expert=expert,
            on_round=on_round,
            **dagger,
        )
        stats["dagger"] = log
        stats["aggregate_samples"] = len(data[0])
    with th.no_grad():
        pol.log_std.fill_(log_std)
    return stats
