"""Task-level reassignment env (``swarmzoo-train reassign``), trained with MaskablePPO.

`ReassignEnv` is a Gymnasium env whose every step is **one decision**: which free mission point
the drone that just finished its point flies to next, and whether it scans there (see
`swarmzoo.baselines.learned_reassign`). Between decisions the real ``uav_swarm_v2`` env runs
(with ``packets=True``) with the parties of the ``learned_reassign_ppo`` team executing the
choices, exactly as at evaluation: the ground station ``gcs`` runs `ReassignStation`, whose
decisions (``pending`` / ``features`` / ``decide``) this env hands to the learner, and each drone
runs its `AmpDrone` (the scripted AMP and flight controller); every party sees only its own
observation and info, and they talk only through the env's channel
(`swarmzoo.training.team_episode.start_team` resets them). The decision features are what the
station's GMP knows. One policy decides for every drone (parameter sharing: the features are
the deciding drone's view), which suits decisions that arrive asynchronously, one drone at a
time, better than the synchronous `ParallelVecEnv`.

* **Observation**: `decision_features` (fixed size; at most ``N_CANDIDATES`` candidates and
  ``N_MATES`` teammates, zero-padded). **Action**: ``Discrete(N_ACTIONS)`` with
  ``action_masks()`` (missing candidates masked; fly-throughs masked once flown points were
  re-opened), as sb3-contrib's MaskablePPO expects.
* **Reward**: ``-(simulated seconds since the previous decision) / time_scale_s``, so an
  episode's return is minus the time it measures divided by ``time_scale_s``: on Find Target the
  episode ends at the first detection (return = -time to find), on Explore at the env's success
  (return = -mission time). An episode that can no longer end well (every point done, drones
  home, no detection / coverage short of the goal) ends with the time left to the step limit as
  its last penalty; the env's step limit truncates. The time, the detection, the success and
  "drones home" (the AMPs of the drones still in the episode are finished, stopped or idle) are
  the trainer's judge-side reading of the env and the drones, never the learner's input.
* **Scenarios**: ``scenarios`` are cycled over resets (with seeds drawn from the reset seed);
  random targets, obstacle layouts and failure times all come from those seeds.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from swarmzoo.baselines.learned_reassign import (
    N_ACTIONS,
    N_DECISION_FEATURES,
    ReassignStation,
    reassign_team,
)
from swarmzoo.envs.channel import STATION
from swarmzoo.envs.seeding import draw_train_seed
from swarmzoo.training.imitation import discounted_returns, fit
from swarmzoo.training.team_episode import make_team_env, start_team

#: AMP states of a drone with nothing left to do (the "drones home" of the module docstring).
_IDLE_AMP = ("finished", "stopped", "idle")


def _learner_decides(features: np.ndarray, mask: np.ndarray) -> int:
    raise RuntimeError("ReassignEnv: the learner makes the station's decisions (step(action))")


class ReassignEnv(gym.Env):
    """One decision per step over the real env (see the module docstring).

    Args:
        scenarios: scenario ids cycled over resets.
        time_scale_s: seconds per unit of (negative) reward.
        end_on_detection: Find Target episodes end at the first detection.
    """

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(
        self,
        scenarios: tuple[str, ...] | list[str] = ("find_target_20x20_random_target",),
        time_scale_s: float = 10.0,
        end_on_detection: bool = True,
        render_mode: str | None = None,
    ) -> None:
        if not scenarios:
            raise ValueError("ReassignEnv.scenarios: give at least one scenario id")
        if not time_scale_s > 0:
            raise ValueError(f"ReassignEnv.time_scale_s: must be > 0, got {time_scale_s}")
        self.scenarios = list(scenarios)
        self.time_scale_s = float(time_scale_s)
        self.end_on_detection = bool(end_on_detection)
        self.render_mode = render_mode
        self.observation_space = spaces.Box(-1.0, 1.0, (N_DECISION_FEATURES,), np.float32)
        self.action_space = spaces.Discrete(N_ACTIONS)
        # the station's chooser is the learner: ReassignEnv drives its decisions itself
        self.team = reassign_team("learned_reassign_ppo", chooser=_learner_decides)
        self._envs: dict[str, Any] = {s: make_team_env(self.team, s) for s in self.scenarios}
        self._rng: np.random.Generator | None = None
        self._episode = 0
        self._mask = np.ones(N_ACTIONS, dtype=bool)

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None or self._rng is None:
            self._rng = np.random.default_rng(seed)
        self.scenario = self.scenarios[self._episode % len(self.scenarios)]
        self._episode += 1
        ep_seed = draw_train_seed(self._rng)
        self.env = self._envs[self.scenario]
        self.run, self._obs, self._infos = start_team(self.team, self.env, ep_seed)
        self.brief = self.env.brief
        station = self.run.parties.get(STATION)
        if station is None:
            raise ValueError(
                f"ReassignEnv: {self.scenario} has no ground station (station='none'); the "
                "reassignment decisions are the station's"
            )
        self.station: ReassignStation = station
        self._steps = 0
        self._t_last = 0.0
        self._agent: str | None = None
        self._begin_step()
        obs, _, terminated, truncated, info = self._advance()
        if terminated or truncated:  # pragma: no cover - no decision at all is not possible
            raise RuntimeError(f"ReassignEnv: {self.scenario} ended before the first decision")
        return obs, info

    def step(self, action: int):
        if self._agent is None:
            raise RuntimeError("ReassignEnv.step() after the episode ended; call reset()")
        self.station.decide(self._agent, int(action))
        return self._advance()

    def action_masks(self) -> np.ndarray:
        """Valid actions of the pending decision (MaskablePPO's hook)."""
        return self._mask.copy()

    # ------------------------------------------------------------------ simulation
    @property
    def now(self) -> float:
        """Simulated seconds of the episode so far (the trainer's clock: steps times dt)."""
        return self._steps * self.brief.dt

    def _begin_step(self) -> None:
        """The station reads its own observation (its messages) and updates its GMP."""
        self.station.begin_step(self._obs[STATION], dict(self._infos.get(STATION) or {}))

    def _drones(self) -> list[str]:
        return [a for a in self.env.agents if a != STATION]

    def _advance(self):
        """Run the env until the next decision or the end; reward the simulated time spent."""
        st, env = self.station, self.env
        while True:
            pending = st.pending()
            if pending:
                self._agent = pending[0]
                feats, self._mask = st.features(self._agent)
                return feats, self._reward(), False, False, {"scenario": self.scenario}
            end = self._ended()
            if end is not None:
                return self._finish(*end)
            acts = self.run.act({a: self._obs[a] for a in self._drones()}, self._infos)
            acts[STATION] = st.end_step()
            self._obs, _, _, _, self._infos = env.step(acts)
            self._steps += 1
            if not env.agents:
                m = env.episode_metrics()
                if m["success"]:
                    return self._finish(True, False, m)
                limit = self.now >= self.brief.max_steps * self.brief.dt - 1e-9
                return self._finish(not limit, limit, m, penalty=not limit)
            self._begin_step()

    def _ended(self):
        """``(terminated, truncated, metrics[, penalty])`` if the episode is over, else None."""
        g = self.station.gmp
        m = self.env.episode_metrics()
        if self.brief.mission == "find_target" and m["target_found"] and self.end_on_detection:
            return True, False, m
        live = g.live()
        if not live:
            return True, False, m, True
        # drones that left the episode (crashed, failed) have stopped: only the others count
        home = all(self.run.parties[a].amp.state in _IDLE_AMP for a in self._drones())
        stuck = all(a in g.done for a in live) and not g.free_points() and home
        if stuck and not (self.brief.mission == "explore" and m["success"]):
            return True, False, m, True
        return None

    def _reward(self) -> float:
        now = self.now
        r = -(now - self._t_last) / self.time_scale_s
        self._t_last = now
        return float(r)

    def _finish(self, terminated: bool, truncated: bool, m: dict, penalty: bool = False):
        r = self._reward()
        if penalty:  # the time left to the step limit
            r -= max(self.brief.max_steps * self.brief.dt - self.now, 0.0) / self.time_scale_s
        self._agent = None
        self._mask = np.ones(N_ACTIONS, dtype=bool)
        info = {
            "scenario": self.scenario,
            "time_to_find_s": m["time_to_find_s"],
            "mission_time_s": m["time_s"] if m["success"] else float("nan"),
            "success": bool(m["success"]),
            "is_success": bool(
                m["success"] or (self.brief.mission == "find_target" and m["target_found"])
            ),
        }
        obs = np.zeros(N_DECISION_FEATURES, dtype=np.float32)
        return obs, float(r), terminated, truncated, info


def make_vec_env(env_cfg: dict[str, Any], n_envs: int, seed: int):
    """``n_envs`` `ReassignEnv` copies (Monitor-wrapped) in a ``DummyVecEnv``, seeded."""
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    scen = list(env_cfg.get("scenarios", []))
    kw = {k: v for k, v in env_cfg.items() if k != "scenarios"}

    def factory(i: int):
        # each copy starts at a different scenario so the mix is even from the first rollout
        order = scen[i % len(scen) :] + scen[: i % len(scen)]
        return lambda: Monitor(ReassignEnv(scenarios=order, **kw))

    venv = DummyVecEnv([factory(i) for i in range(int(n_envs))])
    venv.seed(seed)
    return venv


# ---------------------------------------------------------------------- imitation warm start
def teacher_action(features: np.ndarray, mask: np.ndarray) -> int:
    """The scripted teacher of the warm start (`swarmzoo.baselines.learned_reassign.teacher_choice`,
    also the registered ``learned_reassign_teacher``)."""
    from swarmzoo.baselines.learned_reassign import teacher_choice

    return teacher_choice(features, mask)


def collect_demonstrations(
    env_cfg: dict[str, Any], n_samples: int, seed: int, epsilon: float = 0.2, gamma: float = 1.0
):
    """``(features, masks, teacher actions, returns-to-go)``; with probability ``epsilon`` a
    random valid action is executed instead of the teacher's (the label stays the teacher's)."""
    rng = np.random.default_rng(seed)
    kw = {k: v for k, v in env_cfg.items() if k != "scenarios"}
    env = ReassignEnv(scenarios=list(env_cfg.get("scenarios", [])), **kw)
    X, M, Y, G = [], [], [], []
    obs, _ = env.reset(seed=seed)
    rews: list[float] = []
    while True:
        mask = env.action_masks()
        y = teacher_action(obs, mask)
        X.append(obs)
        M.append(mask)
        Y.append(y)
        a = int(rng.choice(np.flatnonzero(mask))) if rng.random() < epsilon else y
        obs, r, term, trunc, _ = env.step(a)
        rews.append(r)
        if term or trunc:
            G.extend(discounted_returns(rews, gamma))
            rews = []
            if len(X) >= n_samples:
                break
            obs, _ = env.reset()
    return (
        np.asarray(X, np.float32),
        np.asarray(M, bool),
        np.asarray(Y, np.int64),
        np.asarray(G, np.float32),
    )


def pretrain(
    model: Any,
    env_cfg: dict[str, Any],
    seed: int,
    samples: int = 5000,
    epochs: int = 30,
    epsilon: float = 0.2,
    lr: float = 1e-3,
    batch_size: int = 256,
) -> dict[str, float]:
    """Behaviour-clone `teacher_action` into ``model``'s masked actor (cross-entropy over the
    allowed actions) and fit its critic to the demonstrations' returns."""
    import torch as th

    X, M, Y, G = collect_demonstrations(env_cfg, samples, seed, epsilon, model.gamma)
    pol = model.policy
    xs, ms, ys, gs = th.as_tensor(X), th.as_tensor(M), th.as_tensor(Y), th.as_tensor(G)[:, None]

    def batch_loss(idx):
        lat_pi, lat_vf = pol.mlp_extractor(pol.extract_features(xs[idx]))
        logits = pol.action_net(lat_pi).masked_fill(~ms[idx], -1e9)
        loss = th.nn.functional.cross_entropy(logits, ys[idx])
        loss = loss + 0.1 * th.mean((pol.value_net(lat_vf) - gs[idx]) ** 2)
        return loss, {
            "loss": float(loss.detach()) * len(idx),
            "accuracy": float((logits.argmax(-1) == ys[idx]).float().sum()),
        }

    stats = fit(pol, len(xs), batch_loss, epochs, lr, batch_size, seed)
    stats["samples"] = len(xs)
    return stats


def make_callbacks(run_dir: Any = None) -> list:
    """A callback logging, per scenario, the mean time to find / mission time of the last 50
    finished episodes (``reassign/<scenario>/...`` in TensorBoard and ``progress.csv``)."""
    from collections import defaultdict, deque

    from stable_baselines3.common.callbacks import BaseCallback

    class EpisodeTimes(BaseCallback):
        def _on_training_start(self) -> None:
            self.buf: dict[str, deque] = defaultdict(lambda: deque(maxlen=50))

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", []):
                if "episode" not in info or "scenario" not in info:
                    continue
                key = "time_to_find_s" if "find_target" in info["scenario"] else "mission_time_s"
                v = info.get(key, float("nan"))
                self.buf[f"{info['scenario']}/{key}"].append(v)
                self.buf[f"{info['scenario']}/success"].append(float(info.get("is_success", 0)))
            for name, vals in self.buf.items():
                arr = np.asarray(vals, dtype=float)
                if np.isfinite(arr).any():
                    self.logger.record(f"reassign/{name}", float(np.nanmean(arr)))
            return True

    return [EpisodeTimes()]
