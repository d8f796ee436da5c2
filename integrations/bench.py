"""Throughput of swarmzoo through each MARL stack (env steps/s: one step of one world, all its
drones); ``python -m swarmzoo.integrations.bench [--scenario S] [--steps N] [--json PATH]``.

Random actions (uniform in [-1, 1]) on ``collision_mode="penalty"`` worlds, so no drone dies
and every stack steps the same full swarm; episodes end at ``max_steps`` and reset. Training
cases (SB3 PPO through SuperSuit) include the learner. Single process, whatever the machine
has; compare figures from one run only.

The ground station ``gcs`` is in every world (the default ``station="party"``). Each stack
drives it as its integration does: the PettingZoo cases give every agent in ``env.agents`` a
random action of its own space (the station's is empty unless it talks); SuperSuit/SB3 hide it
(`swarmzoo.integrations.parties.DronesOnly`: it sends zeros); TorchRL samples the ``"gcs"``
group's action when the station talks. ``--comm-dim K`` gives every party ``K`` comm floats
(the station then talks).
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np


def _timed(fn: Callable[[], int]) -> float:
    t = time.perf_counter()
    steps = fn()
    return steps / (time.perf_counter() - t)


def _random(env, agent: str, rng: np.random.Generator) -> np.ndarray:
    """A uniform [-1, 1] action of ``agent``'s own action space (the station's may be empty)."""
    return rng.uniform(-1, 1, env.action_space(agent).shape).astype(np.float32)


def pettingzoo_parallel(scenario: str, steps: int, **kw) -> float:
    from swarmzoo.envs import uav_swarm_v2

    env = uav_swarm_v2.parallel_env(scenario, **kw)
    env.reset(seed=0)
    rng = np.random.default_rng(0)

    def run() -> int:
        for _ in range(steps):
            if not env.agents:
                env.reset()
            env.step({a: _random(env, a, rng) for a in env.agents})
        return steps

    return _timed(run)


def pettingzoo_aec(scenario: str, steps: int, **kw) -> float:
    from swarmzoo.envs import uav_swarm_v2

    env = uav_swarm_v2.env(scenario, **kw)
    env.reset(seed=0)
    n = len(env.possible_agents)
    rng = np.random.default_rng(0)

    def run() -> int:
        for _ in range(steps * n):
            if not env.agents:
                env.reset()
            _, _, term, trunc, _ = env.last()
            a = env.agent_selection
            env.step(None if term or trunc else _random(env, a, rng))
        return steps

    return _timed(run)


def supersuit_vec(scenario: str, steps: int, worlds: int = 4, **kw) -> float:
    import supersuit as ss
    from swarmzoo.envs import uav_swarm_v2
    from swarmzoo.integrations.death_padding import death_padded

    venv = ss.concat_vec_envs_v1(
        ss.pettingzoo_env_to_vec_env_v1(death_padded(uav_swarm_v2.parallel_env(scenario, **kw))),
        worlds,
        base_class="stable_baselines3",
    )
    venv.reset()
    rng = np.random.default_rng(0)
    per = steps // worlds
    shape = (venv.num_envs, *venv.action_space.shape)

    def run() -> int:
        for _ in range(per):
            venv.step(rng.uniform(-1, 1, shape).astype(np.float32))
        return per * worlds

    return _timed(run)


def sb3_ppo(scenario: str, steps: int, worlds: int = 4, **kw) -> float:
    import supersuit as ss
    from stable_baselines3 import PPO
    from swarmzoo.envs import uav_swarm_v2
    from swarmzoo.integrations.death_padding import death_padded

    par = uav_swarm_v2.parallel_env(scenario, **kw)
    n = len(par.drones)  # the rows: the station is hidden
    venv = ss.concat_vec_envs_v1(
        ss.pettingzoo_env_to_vec_env_v1(death_padded(par)), worlds, base_class="stable_baselines3"
    )
    model = PPO("MlpPolicy", venv, n_steps=256, batch_size=256, n_epochs=4, device="cpu")
    return _timed(lambda: (model.learn(steps * n), steps)[1])


def torchrl_wrapper(scenario: str, steps: int, **kw) -> float:
    from swarmzoo.integrations.torchrl_env import pettingzoo_env

    env = pettingzoo_env(scenario, seed=0, **kw)
    return _timed(lambda: (env.rollout(steps, break_when_any_done=False), steps)[1])


def torchrl_native(scenario: str, steps: int, worlds: int = 64, **kw) -> float:
    from swarmzoo.integrations.torchrl_native import SwarmzooVecEnv

    env = SwarmzooVecEnv(scenario, num_envs=worlds, seed=0, **kw)
    per = max(steps // worlds, 10)
    return _timed(lambda: (env.rollout(per, break_when_any_done=False), per * worlds)[1])


CASES = {
    "pettingzoo_parallel": pettingzoo_parallel,
    "pettingzoo_aec": pettingzoo_aec,
    "supersuit_vec_4_worlds": supersuit_vec,
    "sb3_ppo_4_worlds": sb3_ppo,
    "torchrl_pettingzoo_wrapper": torchrl_wrapper,
    "torchrl_native_64_worlds": torchrl_native,
}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m swarmzoo.integrations.bench", description=__doc__.splitlines()[0]
    )
    p.add_argument("--scenario", default="find_target_9x10")
    p.add_argument("--steps", type=int, default=2000, help="env steps per case")
    p.add_argument("--max-steps", type=int, default=200, help="episode length")
    p.add_argument("--comm-dim", type=int, default=0, help="comm floats per party per step")
    p.add_argument("--cases", nargs="*", choices=sorted(CASES), default=list(CASES))
    p.add_argument("--json", type=Path)
    args = p.parse_args(argv)
    if args.steps < 10:
        p.error("--steps must be >= 10")
    if args.comm_dim < 0:
        p.error("--comm-dim must be >= 0")
    warnings.filterwarnings("ignore")
    out = {}
    for name in args.cases:
        kw = {"max_steps": args.max_steps, "collision_mode": "penalty"}
        if args.comm_dim:
            kw["comm_dim"] = args.comm_dim
        out[name] = CASES[name](args.scenario, args.steps, **kw)
        print(f"{name:28s} {out[name]:10,.0f} env-steps/s", flush=True)
    if args.json is not None:
        args.json.write_text(
            json.dumps(
                {"scenario": args.scenario, "comm_dim": args.comm_dim, "env_steps_per_s": out},
                indent=1,
            )
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
