"""DAgger for the learned controller: the states the *policy* visits, labelled by the expert.

Behaviour cloning (`swarmzoo.training.controller_env.pretrain`) fits the scripted `PathFollower`
on states the follower itself visits (its actions plus noise). In a crowd the cloned controller
drifts off those states: neighbours that do not veer as the expert would, a drone squeezed
between a teammate and a pole. DAgger (Ross et al., 2011) closes that gap: each round flies the
current policy (its deterministic action, plus ``noise``) in the ``env`` configuration of the
section, labels every visited state with the expert's action on that very state
(`swarmzoo.training.controller_env.expert_action`), adds the samples to the data set and fits
the policy again on the aggregate.

Two sources of policy-visited states per round:

* ``samples`` from the controller env (`swarmzoo.training.controller_env.ControllerEnv`, the
  training env section with ``env`` merged in: e.g. crowds of 8-16 drones);
* ``mission_samples`` from whole missions (`collect_missions`): ``gmp_learned_controller``'s
  GMP/AMP with the policy as its controller, on the ``missions`` listed (scenario + env
  overrides, reset from training seeds), every MoveToPoint/ReturnHome step labelled with the
  command of the AMP's scripted `PathFollower` for the same observation, goal and path. These
  are the states that matter: 16 drones leaving an edge row together, a drone squeezed
  between a teammate and a pole, landing next to clustered homes.

The labelling expert is `PathFollower` with the section's ``bc.expert`` keyword arguments
(e.g. a larger ``safety_m``), in behaviour cloning and DAgger alike.

The YAML (``controller.bc.dagger``)::

    dagger:
      rounds: 6             # collect + refit rounds (0: plain behaviour cloning)
      samples: 25000        # controller-env states per round
      epochs: 10            # passes over the aggregate after each round
      noise: 0.1            # Gaussian noise on the executed policy action (controller env)
      weight: 1.0           # loss weight of DAgger samples (times the near-teammate weight)
      env: {...}            # overrides of the controller env section for its rollouts
      mission_samples: 50000
      mission_noise: 0.05
      mission_max_steps: 1500
      missions: [{scenario: explore_20x30, n_agents: 16}, ...]
      burst_prob: 0.0       # optional pushes (below); off in the shipped section
      burst_steps: [3, 8]
      burst_speed: 0.5

**Pushes** (``burst_prob``, tried, not shipped: no fewer collisions and worse landing near
clustered homes on the development seeds): now and then a drone of the controller env is
pushed for ``burst_steps`` steps toward its nearest lidar hit at ``burst_speed`` (of the max
speed), so states close to poles, which the planner's 0.2 m-margin paths never visit, get
expert labels too.

Mission samples have no controller-task reward, so no critic target (their returns are NaN,
left out of the critic's loss).

Everything is drawn from the run seed (round ``r`` uses ``[seed, 1 + r]``), so the same seed
gives the same data set and the same weights.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from swarmzoo.baselines.learned import LearnedMoveController, controller_scale
from swarmzoo.envs.seeding import draw_train_seed

#: Keys of the ``dagger`` section (``env`` is merged into the controller env section).
DAGGER_KEYS = (
    "rounds",
    "samples",
    "epochs",
    "noise",
    "weight",
    "env",
    "burst_prob",
    "burst_steps",
    "burst_speed",
    "mission_samples",
    "missions",
    "mission_noise",
    "mission_max_steps",
)


def dagger_env_cfg(env_cfg: dict[str, Any], overrides: dict[str, Any] | None) -> dict[str, Any]:
    """The controller env section with the DAgger rollouts' ``overrides`` merged in."""
    out = dict(env_cfg)
    for k, v in (overrides or {}).items():
        if k not in out and k != "scenarios":
            import inspect

            from swarmzoo.training.controller_env import ControllerEnv

            if k not in inspect.signature(ControllerEnv.__init__).parameters:
                raise ValueError(f"controller.bc.dagger.env: unknown key {k!r}")
        if k == "rewards" and isinstance(v, dict):
            v = {**out.get("rewards", {}), **v}
        out[k] = v
    return out


def policy_actor(policy: Any) -> Callable[[np.ndarray], np.ndarray]:
    """``f(X) -> actions``: the SB3 policy's deterministic action (Gaussian mean, clipped to
    [-1, 1], as `swarmzoo.baselines.learned_actor.TorchActor` plays it) for a batch ``X``."""
    import torch as th

    def act(X: np.ndarray) -> np.ndarray:
        with th.no_grad():
            feats = policy.extract_features(th.as_tensor(np.asarray(X, np.float32)))
            lat_pi = policy.mlp_extractor.forward_actor(feats)
            out = policy.action_net(lat_pi).numpy()
        return np.clip(out, -1.0, 1.0).astype(np.float32)

    return act


def collect_on_policy(
    act: Callable[[np.ndarray], np.ndarray],
    env_cfg: dict[str, Any],
    n_samples: int,
    seed: Any,
    noise: float = 0.1,
    gamma: float = 0.99,
    burst_prob: float = 0.0,
    burst_steps: tuple[int, int] | list[int] = (3, 8),
    burst_speed: float = 0.5,
    expert: dict[str, Any] | None = None,
):
    """``(features, expert labels, discounted returns)`` of ``n_samples`` states visited by the
    policy ``act`` (batched: one call per env step) flying ``env_cfg``'s episodes.

    The executed action is ``act``'s plus Gaussian ``noise``; the label is the expert's action
    on the same state; a drone being pushed (``burst_prob``, module docstring) flies toward its
    nearest lidar hit instead. Scenarios are cycled per episode (one env per scenario, re-seeded at
    every reset from ``seed``)."""
    from swarmzoo.baselines.learned_features import controller_layout
    from swarmzoo.planners.flight_controller import PathFollower
    from swarmzoo.training.controller_bc import episode_returns, expert_action, pack_samples
    from swarmzoo.training.controller_env import make_env

    rng = np.random.default_rng(seed)
    b_lo, b_hi = int(burst_steps[0]), int(burst_steps[1])
    scen = list(env_cfg.get("scenarios", ["random"]))
    envs: dict[str, Any] = {}
    X: list[np.ndarray] = []
    Y: list[np.ndarray] = []
    R: list[float] = []
    ep = 0
    while len(X) < n_samples:
        name = scen[ep % len(scen)]
        ep += 1
        if name not in envs:
            envs[name] = make_env(env_cfg, name)
        env = envs[name]
        obs, _ = env.reset(seed=draw_train_seed(rng))
        lidar = controller_layout(env.layout.n_lidar_rays, env.layout.n_teammates)["lidar"]
        push: dict[str, tuple[int, np.ndarray]] = {}  # agent -> (steps left, heading-frame v)
        fol = {a: PathFollower(env.brief, **(expert or {})) for a in env.agents}
        seen_tr = {a: env._trackers[a] for a in env.agents}
        traj: dict[str, list[int]] = {a: [] for a in env.agents}
        rews: dict[str, list[float]] = {a: [] for a in env.agents}
        while env.agents:
            live = list(env.agents)
            for a in live:
                if env._trackers[a] is not seen_tr[a]:  # new goal or hold: new path
                    fol[a].reset()
                    seen_tr[a] = env._trackers[a]
                traj[a].append(len(X))
                X.append(obs[a])
                Y.append(expert_action(env, a, fol[a]))
            pol = act(np.stack([obs[a] for a in live]))
            pol = np.clip(pol + rng.normal(0.0, noise, pol.shape), -1, 1).astype(np.float32)
            if burst_prob > 0:
                starts = rng.random(len(live)) < burst_prob
                for i, a in enumerate(live):
                    if a not in push and starts[i]:
                        rays = obs[a][lidar]
                        ang = 2.0 * np.pi * int(np.argmin(rays)) / len(rays)
                        v = burst_speed * np.array([np.cos(ang), np.sin(ang)], np.float32)
                        push[a] = (int(rng.integers(b_lo, b_hi + 1)), v)
                    if a in push:
                        left, v = push[a]
                        pol[i, :2] = v
                        push[a] = (left - 1, v)
                        if left <= 1:
                            del push[a]
            obs, rew, _, _, _ = env.step(dict(zip(live, pol)))
            for a, r in rew.items():
                rews[a].append(r)
        episode_returns(R, len(X), traj, rews, gamma)
    for env in envs.values():
        env.close()
    return pack_samples(X, Y, R, n_samples)


class _RecordingController(LearnedMoveController):
    """The AMP's ``move_controller`` for mission DAgger: flies the policy ``act`` exactly as
    `swarmzoo.baselines.learned.LearnedMoveController` does (its tracker and features: the
    class is a subclass that takes ``act`` instead of a checkpoint) and appends ``(features,
    expert label)`` to ``sink``, the label being the scripted `PathFollower`'s command for the
    same observation, goal and path (the AMP's default controller, i.e. what ``gmp_paper``
    would fly), in the heading frame."""

    def __init__(
        self, brief, act, sink, rng, noise, expert=None, advance_radius_m: float = 0.25
    ) -> None:
        from swarmzoo.planners.flight_controller import PathFollower

        self.brief, self.act, self.sink, self.rng, self.noise = brief, act, sink, rng, noise
        self.expert = PathFollower(brief, **(expert or {}))
        self.advance_radius_m = float(advance_radius_m)
        self._scale = controller_scale(brief)
        self._tracker = None
        self._path_id: int | None = None

    def reset(self) -> None:
        super().reset()
        self.expert.reset()

    def command(self, obs, layout, target_xyz, yaw_target=None, path=None, speed_scale=1.0):
        from swarmzoo.baselines.learned_features import heading_to_world, world_to_heading

        target = np.asarray(target_xyz, dtype=np.float64)
        f = self.features(obs, layout, target, path)
        if path is None or len(path) < 2:
            path = np.array([layout.get(obs, "pos")[:2], target[:2]], dtype=np.float64)
        yaw = float(layout.get(obs, "yaw")[0])
        w = self.expert.command(obs, layout, target, None, path=path)
        self.sink.append((f, world_to_heading(w, np.cos(yaw), np.sin(yaw))))
        a = self.act(f[None])[0]
        if self.noise > 0:
            a = np.clip(a + self.rng.normal(0.0, self.noise, 4), -1, 1).astype(np.float32)
        return heading_to_world(a, yaw)


def collect_missions(
    act: Callable[[np.ndarray], np.ndarray],
    missions: list[dict[str, Any]],
    n_samples: int,
    seed: Any,
    noise: float = 0.0,
    max_steps: int = 1500,
    expert: dict[str, Any] | None = None,
):
    """``(features, expert labels)`` of ``n_samples`` MoveToPoint/ReturnHome states visited by
    the policy ``act`` flying whole missions: ``gmp_learned_controller``'s team (the paper
    strategy and protocol: the GMP at the ground station, an `AmpDrone` on every drone, talking
    over the env's channel) with the controller `_RecordingController` on every drone, flown by
    `swarmzoo.training.team_episode.run_team_episode` (each party on its own observation).
    ``missions`` lists the env's scenario and overrides, e.g. ``{scenario: explore_20x30,
    n_agents: 16}``, cycled per episode; every episode is reset from a training seed drawn from
    ``seed`` (disjoint from the evaluation seeds) and runs at most ``max_steps`` steps."""
    from swarmzoo.baselines.scripted import gmp_team
    from swarmzoo.planners import strategies
    from swarmzoo.planners.amp import AmpParams
    from swarmzoo.planners.gmp import GmpParams
    from swarmzoo.training.team_episode import run_team_episode

    if not missions:
        raise ValueError("controller.bc.dagger.missions: list at least one mission")
    rng = np.random.default_rng(seed)
    sink: list[tuple[np.ndarray, np.ndarray]] = []
    team = gmp_team(
        "gmp_learned_controller",
        strategies.PaperStrategy,
        gmp_params=GmpParams(protocol="paper"),
        amp_params=AmpParams(protocol="paper"),
        move_controller_factory=lambda brief: _RecordingController(
            brief, act, sink, rng, noise, expert
        ),
    )
    ep = 0
    while len(sink) < n_samples:
        spec = dict(missions[ep % len(missions)])
        ep += 1
        scenario = spec.pop("scenario")
        run_team_episode(
            team,
            scenario,
            draw_train_seed(rng),
            overrides=spec,
            max_steps=int(max_steps),
            stop=lambda: len(sink) >= n_samples,
        )
    sink = sink[: int(n_samples)]
    return (
        np.asarray([f for f, _ in sink], np.float32),
        np.asarray([y for _, y in sink], np.float32),
    )


def run_dagger(
    policy: Any,
    env_cfg: dict[str, Any],
    data: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    refit: Callable[[tuple, int, int], dict[str, float]],
    weights: Callable[[np.ndarray], np.ndarray],
    seed: int,
    rounds: int = 0,
    samples: int = 40000,
    epochs: int = 10,
    noise: float = 0.1,
    weight: float = 1.0,
    env: dict[str, Any] | None = None,
    burst_prob: float = 0.0,
    burst_steps: tuple[int, int] | list[int] = (3, 8),
    burst_speed: float = 0.5,
    mission_samples: int = 0,
    missions: list[dict[str, Any]] | None = None,
    mission_noise: float = 0.0,
    mission_max_steps: int = 1500,
    gamma: float = 0.99,
    expert: dict[str, Any] | None = None,
    on_round: Callable[[int, tuple], None] | None = None,
) -> tuple[tuple, list[dict[str, float]]]:
    """``rounds`` DAgger rounds on top of the behaviour-cloning ``data`` ``(X, Y, R, W)``.

    Each round rolls ``policy`` out in ``env_cfg`` with ``env`` merged in, labels the visited
    states with the expert, appends them (weight ``weight * weights(X)``) and calls
    ``refit(data, epochs, round)``. Returns the aggregate and each round's statistics
    (the refit's plus the round's sample count and near-teammate fraction). ``on_round(r, data)``
    is called after each refit (for saving per-round checkpoints)."""
    if rounds < 0 or samples < 0 or mission_samples < 0 or epochs < 0:
        raise ValueError(
            f"controller.bc.dagger: need rounds, samples, mission_samples, epochs >= 0 "
            f"(got {rounds}, {samples}, {mission_samples}, {epochs})"
        )
    cfg = dagger_env_cfg(env_cfg, env)
    act = policy_actor(policy)
    X, Y, R, W = data
    log: list[dict[str, float]] = []
    for r in range(int(rounds)):
        policy.set_training_mode(False)
        x, y, ret = collect_on_policy(
            act,
            cfg,
            int(samples),
            [int(seed), 1 + r],
            noise,
            gamma,
            burst_prob,
            burst_steps,
            burst_speed,
            expert,
        )
        n_env = len(x)
        if mission_samples:
            # whole missions: no controller-task reward, so no critic target (NaN: left out)
            xm, ym = collect_missions(
                act,
                list(missions or []),
                int(mission_samples),
                [int(seed), 1 + r, 1],
                mission_noise,
                int(mission_max_steps),
                expert,
            )
            x, y = np.concatenate([x, xm]), np.concatenate([y, ym])
            ret = np.concatenate([ret, np.full(len(xm), np.nan, np.float32)])
        before = float(np.mean((act(x) - y) ** 2))  # the policy's error on its own states
        w = (weight * weights(x)).astype(np.float32)
        X, Y = np.concatenate([X, x]), np.concatenate([Y, y])
        R, W = np.concatenate([R, ret]), np.concatenate([W, w])
        stats = dict(refit((X, Y, R, W), int(epochs), r))
        stats.update(
            {
                "round": r,
                "round_samples": len(x),
                "round_env_samples": n_env,
                "round_mission_samples": len(x) - n_env,
                "round_near_mate_fraction": float(np.mean(weights(x) > 1.0)),
                "round_expert_mse_before": before,
                "round_expert_mse_after": float(np.mean((act(x) - y) ** 2)),
                "aggregate": len(X),
            }
        )
        log.append(stats)
        if on_round is not None:
            on_round(r, (X, Y, R, W))
    return (X, Y, R, W), log
