"""Env-speed benchmark: env-steps/s and agent-steps/s of `uav_swarm_v2`, single process.

Cases: the three Table I scenarios and a series of swarm sizes (default 6, 16, 64, 256 drones;
6 is ``explore_20x30``, 64 and 256 the ``explore_swarm_*`` presets, other sizes an Explore zone
scaled to the same density: 100 m^2 per drone, 2 obstacles per 100 m^2). Every case runs seeded
uniform random actions (a pre-drawn pool of 64 joint actions, so action sampling is not timed)
for every party, as a user steps the env: each drone and the ground station ``gcs`` get an
action of their own action space's size (the station's is empty without ``comm_dim``; packet
outboxes, with ``packets``, stay empty: `action_pool`), with all sensors on (lidar, camera
detection, coverage, teammates) in ``collision_mode="penalty"`` so the swarm keeps its size
during the measurement. ``agent-steps`` count the live drones of
each step (the station flies nothing and is not counted). Besides the wall-clock rate it reports
the process CPU-time rate (robust when other jobs share the machine), the rate of the bare
pymunk step of the same world (all substeps of one env step), and a per-step CPU breakdown (µs)
from an instrumented extra run: each sensor, ``world.step`` (pymunk plus the velocity tracker,
altitude/yaw kinematics and collision bookkeeping) and the rest of ``env.step`` (action
parsing, observation assembly, rewards, infos).

Run it with ``swarmzoo-bench`` (the one bench command; ``--vector`` benches the batched core).
"""

from __future__ import annotations

import math
import platform
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from swarmzoo.envs import uav_swarm_v2
from swarmzoo.envs.channel import STATION

TARGET_EXPLORE_STEPS_PER_S = 5000.0
TARGET_SCALING_RATIO = 1.0 / 3.0
TABLE_I = ("find_target_9x10", "find_target_20x20", "explore_20x30")
PRESETS = {6: "explore_20x30", 64: "explore_swarm_64", 256: "explore_swarm_256"}


def swarm_case(n: int) -> tuple[str, dict[str, Any]]:
    """(scenario id, overrides) of the swarm-size case with ``n`` drones."""
    if n in PRESETS:
        return PRESETS[n], {}
    side = float(round(math.sqrt(100.0 * n), 1))
    area = side * side
    return "explore_20x30", {
        "zone": (side, side),
        "n_agents": n,
        "n_obstacles": round(0.02 * area),
        "n_mission_points": max(1, round(area / 16.0)),
    }


def party_action(layout: Any, rng: np.random.Generator, shape: tuple[int, ...] = ()) -> np.ndarray:
    """Uniform random float32 actions in [-1, 1] of one party's `ActionLayout` (``shape`` +
    ``(layout.size,)``), its ``packets`` outbox empty (length 0 = no packet: random bytes there
    would be malformed packets)."""
    a = rng.uniform(-1.0, 1.0, (*shape, layout.size)).astype(np.float32)
    if "packets" in layout.slices:
        a[..., layout.slices["packets"]] = 0.0
    return a


def action_pool(env: Any, size: int, rng: np.random.Generator) -> list[dict[str, np.ndarray]]:
    """``size`` joint actions of a parallel env: one for every party, drones and the station,
    each of its own action space's size (the station's is empty without ``comm_dim``)."""
    sp = env.spaces
    lays = {
        a: sp.station_act_layout if a == STATION else sp.act_layout for a in env.possible_agents
    }
    for a, lay in lays.items():
        assert lay.size == env.action_space(a).shape[0], a
    return [{a: party_action(lay, rng) for a, lay in lays.items()} for _ in range(size)]


def _timed(fn: Callable[[], Any], reps: int) -> float:
    """Best-of-3 mean seconds per call of ``fn`` over ``reps`` calls (process CPU time)."""
    best = math.inf
    for _ in range(3):
        t0 = time.process_time()
        for _ in range(reps):
            fn()
        best = min(best, (time.process_time() - t0) / reps)
    return best


def _breakdown(env: Any, pool: list[dict], k0: int, n_steps: int) -> dict[str, float]:
    """CPU µs per step of each sensor, the world step and the rest, from an instrumented run.

    The sensor methods and ``world.step`` of this env instance are wrapped with thread-CPU-time
    timers for ``n_steps`` more steps of the same action pool (wrapper cost ~0.3 µs per call).
    """
    acc: dict[str, float] = {}
    clock = time.thread_time

    def wrap(obj: Any, name: str, key: str) -> None:
        fn = getattr(obj, name)
        acc[key] = 0.0

        def timed(*a: Any, **k: Any) -> Any:
            t0 = clock()
            r = fn(*a, **k)
            acc[key] += clock() - t0
            return r

        setattr(obj, name, timed)

    s, world = env._core.sensors, env._core.world
    for name, key in (
        ("lidar", "lidar"),
        ("update_coverage", "coverage"),
        ("target_visible", "target"),
        ("nearest_teammates", "teammates"),
    ):
        wrap(s, name, key)
    wrap(world, "step", "world_step")
    t0 = clock()
    for k in range(n_steps):
        env.step(pool[(k0 + k) % 64])
        if not env.agents:
            env.reset()
    total = clock() - t0
    for obj, names in (
        (s, ("lidar", "update_coverage", "target_visible", "nearest_teammates")),
        (world, ("step",)),
    ):
        for name in names:
            if name in vars(obj):
                delattr(obj, name)
    out = {k: v / n_steps * 1e6 for k, v in acc.items()}
    out["sensors_total"] = sum(out[k] for k in ("lidar", "coverage", "target", "teammates"))
    out["rest"] = total / n_steps * 1e6 - out["sensors_total"] - out["world_step"]
    out["total"] = total / n_steps * 1e6
    return out


def bench_case(
    scenario: str, overrides: dict[str, Any], seconds: float, seed: int = 0
) -> dict[str, Any]:
    """Measure one case (see the module docstring)."""
    env = uav_swarm_v2.parallel_env(
        scenario, collision_mode="penalty", max_steps=10**7, **overrides
    )
    env.reset(seed=seed)
    n = env.n
    pool = action_pool(env, 64, np.random.default_rng(seed))
    for k in range(50):  # warm-up: drones take off and spread
        env.step(pool[k % 64])
    steps = agent_steps = 0
    t_wall, t_cpu = time.perf_counter(), time.process_time()
    deadline = t_wall + seconds
    while True:
        for k in range(32):
            agent_steps += len(env.live_drones)
            env.step(pool[(steps + k) % 64])
            if not env.agents:
                env.reset()
        steps += 32
        if time.perf_counter() >= deadline:
            break
    wall = time.perf_counter() - t_wall
    cpu = time.process_time() - t_cpu
    breakdown = _breakdown(env, pool, steps, max(50, min(steps // 4, 20000 // n)))
    bare = _timed(env._core.world.bare_step, max(5, int(2000 / n)))
    breakdown["pymunk_step"] = bare * 1e6
    return {
        "scenario": scenario,
        "overrides": {k: v for k, v in overrides.items()},
        "n_agents": n,
        "steps": steps,
        "wall_s": wall,
        "env_steps_per_s": steps / wall,
        "agent_steps_per_s": agent_steps / wall,
        "cpu_env_steps_per_s": steps / cpu,
        "cpu_agent_steps_per_s": agent_steps / cpu,
        "bare_pymunk_steps_per_s": 1.0 / bare,
        "substeps": env.config.physics.substeps,
        "breakdown_us": breakdown,
    }


def run_env_bench(
    seconds_per_case: float = 3.0, sizes: tuple[int, ...] = (6, 16, 64, 256), seed: int = 0
) -> dict[str, Any]:
    """Run every case; returns a JSON-serialisable dict with ``cases``, ``scaling``, ``targets``."""
    cases = {}
    for sid in TABLE_I:
        cases[sid] = bench_case(sid, {}, seconds_per_case, seed)
    scaling = {}
    for n in sizes:
        sid, ov = swarm_case(n)
        key = sid if not ov and sid in cases else f"swarm_{n}"
        if key not in cases:
            cases[key] = bench_case(sid, ov, seconds_per_case, seed)
        scaling[n] = key
    explore = cases["explore_20x30"]
    ns = sorted(scaling)
    ratio = ratio_cpu = None
    if 6 in scaling and len(ns) > 1:
        big, small = cases[scaling[ns[-1]]], cases[scaling[6]]
        ratio = big["agent_steps_per_s"] / small["agent_steps_per_s"]
        ratio_cpu = big["cpu_agent_steps_per_s"] / small["cpu_agent_steps_per_s"]
    return {
        "machine": {
            "python": platform.python_version(),
            "platform": platform.platform(),
            "processor": platform.processor() or platform.machine(),
            "numpy": np.__version__,
        },
        "seconds_per_case": seconds_per_case,
        "cases": cases,
        "scaling": {
            "sizes": ns,
            "cases": [scaling[k] for k in ns],
            "ratio_largest_vs_6": ratio,
            "cpu_ratio_largest_vs_6": ratio_cpu,
        },
        "targets": {
            "explore_20x30_env_steps_per_s": TARGET_EXPLORE_STEPS_PER_S,
            "explore_ok": explore["env_steps_per_s"] >= TARGET_EXPLORE_STEPS_PER_S,
            "explore_cpu_ok": explore["cpu_env_steps_per_s"] >= TARGET_EXPLORE_STEPS_PER_S,
            "scaling_ratio": TARGET_SCALING_RATIO,
            "scaling_ok": None if ratio is None else ratio >= TARGET_SCALING_RATIO,
        },
    }


def format_env_bench(result: dict[str, Any]) -> str:
    """A plain-text table of `run_env_bench`'s result."""
    lines = [
        (
            f"env bench ({result['seconds_per_case']} s per case, random actions, all sensors, "
            f"collision_mode=penalty; wall clock, CPU time in brackets)"
        ),
        (
            f"{'case':<22}{'N':>5}{'env-steps/s':>20}{'agent-steps/s':>22}{'pymunk/s':>10}"
            f"  CPU us/step: lidar cov tgt mates | world (pymunk) | rest = total"
        ),
    ]
    for name, c in result["cases"].items():
        b = c["breakdown_us"]
        lines.append(
            f"{name:<22}{c['n_agents']:>5}"
            f"{c['env_steps_per_s']:>11.0f} [{c['cpu_env_steps_per_s']:>6.0f}]"
            f"{c['agent_steps_per_s']:>13.0f} [{c['cpu_agent_steps_per_s']:>6.0f}]"
            f"{c['bare_pymunk_steps_per_s']:>10.0f}"
            f"  {b['lidar']:.0f} {b['coverage']:.0f} {b['target']:.0f} {b['teammates']:.0f}"
            f" | {b['world_step']:.0f} ({b['pymunk_step']:.0f}) | {b['rest']:.0f}"
            f" = {b['total']:.0f}"
        )
    sc, tg = result["scaling"], result["targets"]
    if sc["ratio_largest_vs_6"] is not None:
        lines.append(
            f"agent-steps/s at {sc['sizes'][-1]} / at 6 drones: "
            f"{sc['ratio_largest_vs_6']:.2f} wall, {sc['cpu_ratio_largest_vs_6']:.2f} CPU "
            f"(target >= {tg['scaling_ratio']:.2f}: "
            f"{'ok' if tg['scaling_ok'] else 'MISSED'})"
        )
    ex = result["cases"]["explore_20x30"]
    lines.append(
        f"explore_20x30: {ex['env_steps_per_s']:.0f} env-steps/s wall "
        f"({'ok' if tg['explore_ok'] else 'MISSED'}), "
        f"{ex['cpu_env_steps_per_s']:.0f} per CPU-second "
        f"({'ok' if tg['explore_cpu_ok'] else 'MISSED'}); target >= "
        f"{tg['explore_20x30_env_steps_per_s']:.0f} (wall < CPU rate means other jobs "
        f"shared the cores)"
    )
    return "\n".join(lines)
