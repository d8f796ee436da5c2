"""``swarmzoo-bench --vector [--peers]``: throughput of the batched core, and of its peers.

Cases (one process; numpy and, for the peers, torch on one thread each):

- ``explore_20x30`` (6 drones, every sensor) through `uav_swarm_v2.vector_env` for
  ``B`` in ``sizes`` (default 1, 64, 256, 1024), and through the PettingZoo ``parallel_env`` (the
  ``B = 1`` dict API a PettingZoo user steps);
- the same at ``B`` = max(sizes) and through ``parallel_env`` with the channel on:
  ``comm_dim=8`` (each drone's action carries 8 comm floats that the channel broadcasts to its
  teammates and the station; each observation gets the delivered vectors);
- ``explore_swarm_256`` at ``B = 16``;
- with ``peers``: MPE2 ``simple_spread_v3`` (N = 6, the PettingZoo parallel API) and VMAS
  ``navigation`` (N = 6, its default lidar of 12 rays, CPU, continuous actions) at 1 and
  max(sizes) envs, when those packages are installed (the ``peers`` extra).

Every party acts on every step, as a user drives the env: each drone and the ground station
``gcs`` get an action of their own action space's size (the station's is empty without
``comm_dim``; in ``vector_env`` it goes in ``station_actions``; packet outboxes stay empty).
Settings shared with `swarmzoo.eval.bench_env`: uniform random actions from a fixed pool,
``collision_mode="penalty"`` and no step limit, so drones fly the whole run (no resets inside
the timing; a crash would take a drone out of the work). Each case is timed for ``seconds``
per round; the rounds run every case in turn (interleaved) and the figure is the median over
rounds, so a slow spell of a shared machine hits every case alike. ``env-steps/s`` counts one
step of one world; ``agent-steps/s`` the live drones of those steps (the station flies nothing
and is not counted; every peer agent is). Memory: the resident-set growth of building and
resetting ``B`` = max(sizes) worlds (no channel), divided by ``B``.
"""

from __future__ import annotations

import os
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from swarmzoo.eval.bench_env import action_pool, party_action

SCENARIO = "explore_20x30"
_KW = {"collision_mode": "penalty", "max_steps": 10**7}
COMM_DIM = 8
PZ = "swarmzoo parallel_env (PettingZoo)"
PZ_COMM = f"swarmzoo parallel_env comm_dim={COMM_DIM} (PettingZoo)"
MPE = "MPE2 simple_spread N=6"
TARGET_PZ_VS_MPE = 4.0
TARGET_COMM_VS_VMAS = 1.2


def _rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def _timed(step: Callable[[], int], seconds: float) -> tuple[float, float]:
    """(steps/s, agent-steps/s) of ``step`` (returns the agent-steps it did) over ``seconds``."""
    n = agents = 0
    t0 = time.perf_counter()
    deadline = t0 + seconds
    while True:
        for _ in range(4):
            agents += step()
            n += 1
        if time.perf_counter() >= deadline:
            break
    wall = time.perf_counter() - t0
    return n / wall, agents / wall


def _vector_case(
    scenario: str, B: int, seed: int = 0, **overrides: Any
) -> tuple[Callable[[], int], int]:
    from swarmzoo.envs import uav_swarm_v2

    venv = uav_swarm_v2.vector_env(scenario, num_envs=B, **_KW, **overrides)
    venv.reset(seed=seed)
    rng = np.random.default_rng(seed)
    pool = party_action(venv.act_layout, rng, (16, B, venv.n_agents))
    st_pool: list[Any] = [None] * 16
    if venv.has_station:  # the station acts too (an empty action without comm_dim)
        st_pool = list(party_action(venv.spaces.station_act_layout, rng, (16, B)))
    k = [0]

    def step() -> int:
        live = int(np.count_nonzero(venv.active))
        j = k[0] % 16
        venv.step(pool[j], station_actions=st_pool[j])
        k[0] += 1
        return live

    for _ in range(50):  # warm-up: drones take off and spread
        step()
    return step, B


def _dict_stepper(env, pool: list[dict[str, np.ndarray]], count=None) -> Callable[[], int]:
    """A step function for a PettingZoo parallel env over an action pool (resets when done);
    it returns ``count(env)`` (default: ``len(env.agents)``), the agents it stepped."""
    k = [0]

    def step() -> int:
        live = len(env.agents) if count is None else count(env)
        env.step(pool[k[0] % len(pool)])
        k[0] += 1
        if not env.agents:
            env.reset()
        return live

    return step


def _parallel_case(scenario: str, seed: int = 0, **overrides: Any) -> tuple[Callable[[], int], int]:
    from swarmzoo.envs import uav_swarm_v2

    env = uav_swarm_v2.parallel_env(scenario, **_KW, **overrides)
    env.reset(seed=seed)
    pool = action_pool(env, 64, np.random.default_rng(seed))
    step = _dict_stepper(env, pool, count=lambda e: len(e.live_drones))
    for _ in range(50):
        step()
    return step, 1


def _mpe_case(seed: int = 0) -> tuple[Callable[[], int], int] | None:
    try:
        from mpe2 import simple_spread_v3
    except ImportError:
        return None
    env = simple_spread_v3.parallel_env(N=6, max_cycles=10**9, continuous_actions=True)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    return _dict_stepper(
        env,
        [
            {a: rng.uniform(0.0, 1.0, 5).astype(np.float32) for a in env.possible_agents}
            for _ in range(64)
        ],
    ), 1


def _vmas_case(B: int, seed: int = 0) -> tuple[Callable[[], int], int] | None:
    try:
        import torch
        import vmas
    except ImportError:
        return None
    env = vmas.make_env(
        "navigation",
        num_envs=B,
        device="cpu",
        continuous_actions=True,
        n_agents=6,
        seed=seed,
        max_steps=None,
    )
    env.reset()
    g = torch.Generator().manual_seed(seed)
    pool = [[torch.rand(B, 2, generator=g) * 2 - 1 for _ in range(6)] for _ in range(16)]
    k = [0]

    def step() -> int:
        env.step(pool[k[0] % 16])
        k[0] += 1
        return 6 * B

    for _ in range(10):
        step()
    return step, B


def run_vector_bench(
    sizes: tuple[int, ...] = (1, 64, 256, 1024),
    seconds: float = 2.0,
    rounds: int = 3,
    peers: bool = False,
    swarm: bool = True,
) -> dict[str, Any]:
    """Measure every case (see the module docstring); returns a JSON-ready dict."""
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass
    cases: dict[str, tuple[Callable[[], int], int]] = {}
    meta: dict[str, dict[str, Any]] = {}
    rss0 = _rss_bytes()
    big = max(sizes)
    cases[f"swarmzoo vector B={big}"] = _vector_case(SCENARIO, big)
    mem_per_world = (_rss_bytes() - rss0) / big
    for B in sorted(sizes):
        if B != big:
            cases[f"swarmzoo vector B={B}"] = _vector_case(SCENARIO, B)
    comm_name = f"swarmzoo vector B={big} comm_dim={COMM_DIM}"
    cases[comm_name] = _vector_case(SCENARIO, big, comm_dim=COMM_DIM)
    cases[PZ] = _parallel_case(SCENARIO)
    cases[PZ_COMM] = _parallel_case(SCENARIO, comm_dim=COMM_DIM)
    if swarm:
        cases["swarmzoo vector explore_swarm_256 B=16"] = _vector_case("explore_swarm_256", 16)
    missing = []
    vmas_big = f"VMAS navigation N=6 envs={big}"
    if peers:
        for name, make in (
            (MPE, _mpe_case),
            ("VMAS navigation N=6 envs=1", lambda: _vmas_case(1)),
            (vmas_big, lambda: _vmas_case(big)),
        ):
            if name in cases:
                continue
            c = make()
            if c is None:
                missing.append(name)
            else:
                cases[name] = c
    samples: dict[str, list[tuple[float, float]]] = {k: [] for k in cases}
    for _ in range(rounds):
        for name, (step, B) in cases.items():
            sps, aps = _timed(step, seconds)
            samples[name].append((sps * B, aps))
    for name, (_, B) in cases.items():
        env_sps = statistics.median(s[0] for s in samples[name])
        ag_sps = statistics.median(s[1] for s in samples[name])
        meta[name] = {
            "num_envs": B,
            "env_steps_per_s": env_sps,
            "agent_steps_per_s": ag_sps,
            "rounds": [s[0] for s in samples[name]],
        }
    out: dict[str, Any] = {
        "cases": meta,
        "seconds_per_round": seconds,
        "rounds": rounds,
        "memory_bytes_per_world": mem_per_world,
        "memory_worlds": big,
        "cpu": _cpu_name(),
        "missing_peers": missing,
    }
    ref = meta[f"swarmzoo vector B={big}"]["env_steps_per_s"]
    ratios = {}
    for peer in (vmas_big, "VMAS navigation N=6 envs=1", MPE):
        if peer in meta:
            ratios[f"vector B={big} / {peer}"] = ref / meta[peer]["env_steps_per_s"]
    if vmas_big in meta:
        ratios[f"vector B={big} comm_dim={COMM_DIM} / {vmas_big} (agent-steps)"] = (
            meta[comm_name]["agent_steps_per_s"] / meta[vmas_big]["agent_steps_per_s"]
        )
    pz_key = f"parallel_env / {MPE}"
    if MPE in meta:
        for key, pz in ((pz_key, PZ), (f"parallel_env comm_dim={COMM_DIM} / {MPE}", PZ_COMM)):
            ratios[key] = meta[pz]["env_steps_per_s"] / meta[MPE]["env_steps_per_s"]
    out["ratios"] = ratios
    out["side_by_side"] = {
        "num_envs": big,
        "cases": [f"swarmzoo vector B={big}", comm_name, vmas_big],
        "vs": vmas_big if vmas_big in meta else None,
    }
    r_pz = ratios.get(pz_key)
    r_comm = ratios.get(f"vector B={big} comm_dim={COMM_DIM} / {vmas_big} (agent-steps)")
    out["targets"] = {
        "parallel_env_vs_mpe2": TARGET_PZ_VS_MPE,
        "parallel_env_vs_mpe2_ok": None if r_pz is None else r_pz >= TARGET_PZ_VS_MPE,
        "vector_comm_vs_vmas": TARGET_COMM_VS_VMAS,
        "vector_comm_vs_vmas_ok": None if r_comm is None else r_comm >= TARGET_COMM_VS_VMAS,
    }
    return out


def _cpu_name() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return f"{line.split(':', 1)[1].strip()} ({os.cpu_count()} cores)"
    except OSError:
        pass
    return f"unknown ({os.cpu_count()} cores)"


def format_vector_bench(r: dict[str, Any]) -> str:
    """A markdown table of `run_vector_bench`'s results."""
    lines = [
        (
            f"Vector bench on {r['cpu']}: median of {r['rounds']} interleaved rounds of "
            f"{r['seconds_per_round']:g} s, one thread."
        ),
        "",
        "| case | envs | env-steps/s | agent-steps/s |",
        "|---|---:|---:|---:|",
    ]
    for name, m in r["cases"].items():
        lines.append(
            f"| {name} | {m['num_envs']} | {m['env_steps_per_s']:,.0f} | "
            f"{m['agent_steps_per_s']:,.0f} |"
        )
    side = r.get("side_by_side")
    if side and side["vs"]:
        vs = r["cases"][side["vs"]]["agent_steps_per_s"]
        lines += [
            "",
            f"Side by side at {side['num_envs']:,} envs (6 agents per env):",
            "",
            "| case | env-steps/s | agent-steps/s | agent-steps vs VMAS |",
            "|---|---:|---:|---:|",
        ]
        for name in side["cases"]:
            m = r["cases"][name]
            lines.append(
                f"| {name} | {m['env_steps_per_s']:,.0f} | {m['agent_steps_per_s']:,.0f} | "
                f"{m['agent_steps_per_s'] / vs:.2f}x |"
            )
    lines.append("")
    lines.append(
        f"Memory: {r['memory_bytes_per_world'] / 1024:,.0f} KiB per world "
        f"({r['memory_worlds']} worlds of {SCENARIO}: "
        f"{r['memory_bytes_per_world'] * r['memory_worlds'] / 2**20:,.0f} MiB)."
    )
    for k, v in r["ratios"].items():
        lines.append(f"Ratio {k}: {v:.2f}x")
    tg = r.get("targets", {})
    for key, what in (
        ("parallel_env_vs_mpe2", "parallel_env / MPE2 env-steps/s"),
        ("vector_comm_vs_vmas", f"vector comm_dim={COMM_DIM} / VMAS agent-steps/s"),
    ):
        if tg.get(f"{key}_ok") is not None:
            ok = "ok" if tg[f"{key}_ok"] else "MISSED"
            lines.append(f"Target {what} >= {tg[key]:g}x: {ok}")
    if r["missing_peers"]:
        lines.append(
            f"Not measured (package missing; install the 'peers' extra): "
            f"{', '.join(r['missing_peers'])}"
        )
    return "\n".join(lines)
