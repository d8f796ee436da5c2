"""Throughput of swarmzoo through each MARL stack (env steps/s: one step of one world, all its
drones); ``python -m swarmzoo.integrations.bench [--scenario S] [--steps N] [--json PATH]``.

Random actions (uniform in [-1, 1]) on ``collision_mode="penalty"`` worlds, so no drone dies
and every stack steps the same full swarm; episodes end at ``max_steps`` and reset. Training
cases (SB3 PPO through SuperSuit) include the learner. Single process, whatever the machine
has; compare figures from one run only.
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


def pettingzoo_parallel(scenario: str, steps: int, **kw) -> float:
    from swarmzoo.envs import uav_swarm_v1

    env = uav_swarm_v1.parallel_env(scenario, **kw)
    env.reset(seed=0)
    rng = np.random.default_rng(0)

    def run() -> int:
        for _ in range(steps):
            if not env.agents:
                env.reset()
            env.step({a: rng.uniform(-1, 1, 4).astype(np.float32) for a in env.agents})
        return steps

    return _timed(run)


def pettingzoo_aec(scenario: str, steps: int, **kw) -> float:
    from swarmzoo.envs import uav_swarm_v1

    env = uav_swarm_v1.env(scenario, **kw)
    env.reset(seed=0)
    n = len(env.possible_agents)
    rng = np.random.default_rng(0)

    def run() -> int:
        for _ in range(steps * n):
            if not env.agents:
                env.reset()
            _, _, term, trunc, _ = env.last()
            env.step(None if term or trunc else rng.uniform(-1, 1, 4).astype(np.float32))
        return steps

    return _timed(run)


def supersuit_vec(scenario: str, steps: int, worlds: int = 4, **kw) -> float:
    import supersuit as ss
    from swarmzoo.envs import uav_swarm_v1
    from swarmzoo.integrations.death_padding import death_padded

    venv = ss.concat_vec_envs_v1(
        ss.pettingzoo_env_to_vec_env_v1(death_padded(uav_swarm_v1.parallel_env(scenario, **kw))),
        worlds,
        base_class="stable_baselines3",
    )
    venv.reset()
    rng = np.random.default_rng(0)
    per = steps // worlds

    def run() -> int:
        for _ in range(per):
            venv.step(rng.uniform(-1, 1, (venv.num_envs, 4)).astype(np.float32))
        return per * worlds

    return _timed(run)


def sb3_ppo(scenario: str, steps: int, worlds: int = 4, **kw) -> float:
    import supersuit as ss
    from stable_baselines3 import PPO
    from swarmzoo.envs import uav_swarm_v1
    from swarmzoo.integrations.death_padding import death_padded

    par = uav_swarm_v1.parallel_env(scenario, **kw)
    n = len(par.possible_agents)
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
    p.add_argument("--cases", nargs="*", choices=sorted(CASES), default=list(CASES))
    p.add_argument("--json", type=Path)
    args = p.parse_args(argv)
    if args.steps < 10:
        p.error("--steps must be >= 10")
    warnings.filterwarnings("ignore")
    out = {}
    for name in args.cases:
        out[name] = CASES[name](
            args.scenario, args.steps, max_steps=args.max_steps, collision_mode="penalty"
        )
        print(f"{name:28s} {out[name]:10,.0f} env-steps/s", flush=True)
    if args.json is not None:
        args.json.write_text(
            json.dumps({"scenario": args.scenario, "env_steps_per_s": out}, indent=1)
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
