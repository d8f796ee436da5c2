"""Run episodes of a registered team on a scenario: serially, on local processes, or on Ray.

Episodes are independent (own env seeded by the episode seed, each party's policy seeded by
`swarmzoo.envs.seeding.policy_seed` of it and the party's index: a `SeedSequence` spawn with the
policy's own key, so no policy can replay the env's random stream), so they spread over worker
processes (`concurrent.futures.ProcessPoolExecutor`) or a Ray cluster and give the same records
however they ran: `run_many` sorts by seed, and only ``plan_cpu_ms`` (a timing) differs between
runs.

The env and the team are made by name: ``swarmzoo.envs.uav_swarm_v2.parallel_env(scenario=...,
**overrides)`` with the team's env options (its message format: ``packets``, ``comm_dim``), and
``swarmzoo.baselines.registry.make_team(name)``. Tests may inject other factories (module-level
callables, so they pickle for worker processes).

What each party gets (`swarmzoo.baselines.team_run.TeamRun`): its seed, the `MissionBrief`, its
own observation and its own infos (numeric events only), every step. Never the env,
``state()``, the metrics, the episode seed or another party's data: everything between parties
travels through the env's channel.

Isolation (``isolation=``): ``"process"`` runs every party's policy in its own OS process
(`swarmzoo.eval.party_process`), which receives its data by value and cannot reach the env,
the seeds or the metrics; a party that raises, dies, runs out of its memory or time budget, or
sends a malformed action ends its episode as a failure with the reason in ``fault``.
``"inline"`` runs them in this process (debugging, tests, training): the data handed over is
the same, but in-process Python can reach the env by frame or ``gc`` inspection, and a
policy's exception is raised. Either way the judge checks itself: a success faster than the
episode's lower bound is recorded as a ``violation`` and counts as a failure.

Seeds (``secret=``): a `swarmzoo.eval.secret_seeds.SecretSeeds` derives each party's seed from
the episode seed with the run's secret salt; without it, the public `party_seeds`.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from swarmzoo.eval.metrics import EpisodeRecord
from swarmzoo.eval.party_process import Limits, PartyFault, ProcessTeamRun
from swarmzoo.eval.secret_seeds import SecretSeeds

EnvFactory = Callable[..., Any]
#: How parties run (`run_episode`'s ``isolation``).
ISOLATIONS = ("process", "inline")
#: A success this much faster than the lower bound is a violation (the bound's own rounding).
BOUND_TOLERANCE_S = 1e-6
PolicyFactory = Callable[..., Any]


class EpisodeObserver(Protocol):
    """Hooks called by `run_episode` (recorders and plot traces implement these)."""

    def on_reset(self, env: Any, policy: Any) -> None: ...

    def on_step(self, env: Any, policy: Any, infos: dict[str, Any]) -> None: ...

    def on_end(self, env: Any, policy: Any, record: EpisodeRecord) -> None: ...


def default_env_factory(scenario: str, **overrides: Any) -> Any:
    """``uav_swarm_v2.parallel_env(scenario=scenario, **overrides)``."""
    from swarmzoo.envs import uav_swarm_v2

    return uav_swarm_v2.parallel_env(scenario=scenario, **overrides)


def default_policy_factory(name: str) -> Any:
    """``swarmzoo.baselines.registry.make_team(name)``."""
    from swarmzoo.baselines.registry import make_team

    return make_team(name)


def _float(x: Any) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def _bound_for(env: Any, brief: Any) -> float:
    """The makespan lower bound of this episode (NaN if it cannot be computed)."""
    from swarmzoo.eval.lower_bound import lower_bound_from_env

    try:
        return float(lower_bound_from_env(env).value_s)
    except (NotImplementedError, KeyError, AttributeError):
        return math.nan


def run_episode(
    policy_name: str,
    scenario: str,
    seed: int,
    *,
    record: EpisodeObserver | Sequence[EpisodeObserver] | None = None,
    max_steps: int | None = None,
    env_factory: EnvFactory | None = None,
    policy_factory: PolicyFactory | None = None,
    compute_bound: bool = True,
    overrides: dict[str, Any] | None = None,
    isolation: str = "inline",
    limits: Limits | None = None,
    secret: SecretSeeds | None = None,
) -> EpisodeRecord:
    """Play one episode and return its `EpisodeRecord`.

    Args:
        policy_name: a registry name (``swarmzoo.baselines.registry.list_policies()``).
        scenario: a scenario id (``swarmzoo.envs.list_scenarios()``) or a YAML path.
        seed: the env reset seed; each party gets ``policy_seed(seed, party index)``.
        record: observer(s) whose hooks see the env and the team's `TeamRun` (rerun recorder,
            plot trace).
        max_steps: stop after this many steps even if the env has not ended (the episode then
            counts as unsuccessful unless it already succeeded); ``None`` = the env's own limit.
        env_factory, policy_factory: override how the env and the team (``name -> Team``) are
            made (tests).
        compute_bound: also compute the makespan lower bound (``lower_bound_s``).
        overrides: scenario/env keys passed to the env factory (``n_agents=8``, ...).
        isolation: ``"process"`` (each party in its own process) or ``"inline"`` (module
            docstring); ``policy_factory`` must then be a picklable module-level callable.
        limits: the parties' time and memory budgets (isolated runs; default `Limits()`).
        secret: the run's secret seeds (party seeds derived from them), or None (public).
    """
    if isolation not in ISOLATIONS:
        raise ValueError(f"isolation: {isolation!r} is not one of {list(ISOLATIONS)}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed must be an int, got {type(seed).__name__}")
    if max_steps is not None and (not isinstance(max_steps, (int, np.integer)) or max_steps < 1):
        raise ValueError(f"max_steps must be a positive int or None, got {max_steps!r}")
    observers: list[EpisodeObserver]
    if record is None:
        observers = []
    elif isinstance(record, (list, tuple)):
        observers = list(record)
    else:
        observers = [record]
    wall0 = time.perf_counter()
    from swarmzoo.baselines.team_run import TeamRun, env_overrides, party_seeds

    factory = policy_factory or default_policy_factory
    team = factory(policy_name)
    env = (env_factory or default_env_factory)(scenario, **env_overrides(team, overrides))
    policy: Any = None
    try:
        obs, infos = env.reset(seed=int(seed))
        base = env.unwrapped
        brief = base.brief
        parties = list(obs)
        own = (
            secret.party_seeds(int(seed), parties)
            if secret is not None
            else party_seeds(int(seed), parties, brief.n_agents)
        )
        if isolation == "process":
            policy = ProcessTeamRun(policy_name, own, factory=policy_factory, limits=limits)
        else:
            policy = TeamRun(team, own)
        bound = _bound_for(env, brief) if compute_bound else math.nan
        limit = int(max_steps) if max_steps is not None else None
        steps, fault = 0, ""
        try:
            policy.reset(brief, obs, infos)
            for ob in observers:
                ob.on_reset(env, policy)
            while env.agents and (limit is None or steps < limit):
                actions = policy.act({a: obs[a] for a in env.agents}, infos)
                if isolation == "process":
                    check_actions(env, actions)
                obs, _rew, _term, _trunc, infos = env.step(actions)
                steps += 1
                for ob in observers:
                    ob.on_step(env, policy, infos)
        except PartyFault as f:
            fault = str(f)
        cpu = policy.cpu_total_s
        m = env.unwrapped.episode_metrics()
        success = bool(m["success"]) and not fault
        sim_time = _float(m["time_s"])
        violation = ""
        if success and math.isfinite(bound) and sim_time < bound - BOUND_TOLERANCE_S:
            violation = (
                f"success at {sim_time:.2f} s, below the episode's lower bound of {bound:.2f} s"
            )
            success = False
        rec = EpisodeRecord(
            policy=str(policy_name),
            scenario=str(scenario),
            seed=int(seed),
            success=success,
            mission_time_s=sim_time if success else math.nan,
            time_to_find_s=_float(m.get("time_to_find_s", math.nan)),
            coverage=_float(m["coverage"]),
            path_length_m=_float(m["path_length_m"]),
            collisions=int(m["collisions"]),
            plan_cpu_ms=1000.0 * cpu,
            steps=steps,
            n_agents=len(brief.agents),
            lower_bound_s=bound,
            sim_time_s=sim_time,
            wall_s=time.perf_counter() - wall0,
            drones_lost=int(m.get("drones_lost", 0)),
            drones_crashed=int(m.get("drones_crashed", 0)),
            drones_failed=int(m.get("drones_failed", 0)),
            fault=fault,
            violation=violation,
        )
        for ob in observers:
            ob.on_end(env, policy, rec)
        return rec
    finally:
        if isinstance(policy, ProcessTeamRun):
            policy.close()
        close = getattr(env, "close", None)
        if close is not None:
            close()


def check_actions(env: Any, actions: dict[str, Any]) -> None:
    """Each live party's action must be a finite array of its action space's shape (else a
    `PartyFault` naming the party): the judge never hands the env a malformed action."""
    for p in env.agents:
        if p not in actions:
            raise PartyFault(p, "sent no action")
        try:
            a = np.asarray(actions[p], dtype=np.float64)
        except (TypeError, ValueError):
            raise PartyFault(p, f"sent an action that is not numeric ({type(actions[p]).__name__})")
        want = env.action_space(p).shape
        if a.shape != want:
            raise PartyFault(p, f"sent an action of shape {a.shape}, expected {want}")
        if not np.all(np.isfinite(a)):
            raise PartyFault(p, "sent an action that is not finite (NaN or inf)")


@dataclass(frozen=True)
class EpisodeSpec:
    """One episode to run: policy name, scenario id, seed (and runner options)."""

    policy: str
    scenario: str
    seed: int
    max_steps: int | None = None
    env_factory: EnvFactory | None = None
    policy_factory: PolicyFactory | None = None
    compute_bound: bool = True
    overrides: tuple[tuple[str, Any], ...] = ()
    isolation: str = "inline"
    limits: Limits | None = None
    secret: SecretSeeds | None = None


@dataclass(frozen=True)
class EpisodeError:
    """An episode that raised instead of finishing (``message``: exception type and text)."""

    policy: str
    scenario: str
    seed: int
    message: str


def _run_spec(spec: EpisodeSpec) -> EpisodeRecord:
    return run_episode(
        spec.policy,
        spec.scenario,
        spec.seed,
        max_steps=spec.max_steps,
        env_factory=spec.env_factory,
        policy_factory=spec.policy_factory,
        compute_bound=spec.compute_bound,
        overrides=dict(spec.overrides),
        isolation=spec.isolation,
        limits=spec.limits,
        secret=spec.secret,
    )


def _run_spec_safe(spec: EpisodeSpec) -> EpisodeRecord | EpisodeError:
    try:
        return _run_spec(spec)
    except Exception as exc:  # noqa: BLE001 - reported per episode, the batch goes on
        return EpisodeError(spec.policy, spec.scenario, spec.seed, f"{type(exc).__name__}: {exc}")


def _progress(total: int, desc: str, enabled: bool) -> Any:
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, disable=not enabled, leave=False, dynamic_ncols=True)


def _resolve_workers(workers: int | None, n_jobs: int) -> int:
    if workers is None:
        workers = os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise ValueError(f"workers must be a positive int or None, got {workers!r}")
    return max(1, min(int(workers), n_jobs))


def _ray_map(
    fn: Callable[[EpisodeSpec], Any], specs: list[EpisodeSpec], address: str, bar: Any
) -> list[Any]:
    try:
        import ray
    except ImportError as exc:  # pragma: no cover - depends on the optional extra
        raise ImportError(
            "--ray needs the optional 'ray' extra: pip install 'swarmzoo[ray]'"
        ) from exc
    if not ray.is_initialized():
        if address == "local":
            ray.init(include_dashboard=False, log_to_driver=False)
        else:
            try:
                ray.init(address=address, log_to_driver=False)
            except ConnectionError as exc:
                raise RuntimeError(
                    f"no Ray cluster at {address!r} ({exc}); start one with `ray start --head`, "
                    "or use ray='local' to start a local instance"
                ) from exc
    remote = ray.remote(fn)
    refs = [remote.remote(s) for s in specs]
    pending = list(refs)
    while pending:  # wait in completion order for the progress bar
        done, pending = ray.wait(pending, num_returns=1)
        bar.update(len(done))
    return ray.get(refs)  # results in the order of specs


def run_batch(
    specs: Sequence[EpisodeSpec],
    *,
    workers: int | None = None,
    ray: str | None = None,
    progress: bool = True,
    desc: str = "episodes",
    errors: str = "raise",
    mp_context: str = "spawn",
) -> list[EpisodeRecord | EpisodeError]:
    """Run many episodes (any mix of policies and scenarios) on one pool or Ray.

    Returns results in the order of ``specs``. ``errors="raise"`` re-raises the first failing
    episode's exception; ``"return"`` puts an `EpisodeError` in its place.
    """
    if errors not in ("raise", "return"):
        raise ValueError(f"errors must be 'raise' or 'return', got {errors!r}")
    specs = list(specs)
    fn: Callable[[EpisodeSpec], Any] = _run_spec if errors == "raise" else _run_spec_safe
    results: list[Any] = [None] * len(specs)
    with _progress(len(specs), desc, progress) as bar:
        if ray is not None:
            return _ray_map(fn, specs, str(ray), bar)
        n = _resolve_workers(workers, max(len(specs), 1))
        if n == 1:
            for i, s in enumerate(specs):
                results[i] = fn(s)
                bar.update(1)
            return results
        ctx = mp.get_context(mp_context)
        with ProcessPoolExecutor(max_workers=n, mp_context=ctx) as pool:
            futures = {pool.submit(fn, s): i for i, s in enumerate(specs)}
            for fut in as_completed(futures):
                results[futures[fut]] = fut.result()
                bar.update(1)
    return results


def run_many(
    policy: str,
    scenario: str,
    seeds: Iterable[int],
    *,
    workers: int | None = None,
    ray: str | None = None,
    progress: bool = True,
    max_steps: int | None = None,
    env_factory: EnvFactory | None = None,
    policy_factory: PolicyFactory | None = None,
    compute_bound: bool = True,
    mp_context: str = "spawn",
    overrides: dict[str, Any] | None = None,
    isolation: str = "inline",
    limits: Limits | None = None,
    secret: SecretSeeds | None = None,
) -> list[EpisodeRecord]:
    """Run one episode per seed and return the records sorted by seed.

    Args:
        workers: local worker processes; ``None`` = ``os.cpu_count()``; 1 runs in this process.
        ray: ``None`` (local), ``"auto"`` (join a running cluster), ``"local"`` (start a local
            Ray instance) or a cluster address; an already initialised Ray is used as is.
        progress: show a tqdm bar.
        mp_context: start method of the worker processes (``"spawn"`` or ``"fork"``...).
        overrides: scenario/env keys for every episode's env (``n_agents=8``, ...).
        isolation, limits, secret: as `run_episode`'s.
    """
    seed_list = sorted({int(s) for s in seeds})
    if not seed_list:
        raise ValueError("seeds must contain at least one seed")
    _resolve_workers(workers, 1)  # validate before starting anything
    ov = tuple(sorted((overrides or {}).items()))
    specs = [
        EpisodeSpec(
            policy,
            scenario,
            s,
            max_steps,
            env_factory,
            policy_factory,
            compute_bound,
            ov,
            isolation,
            limits,
            secret,
        )
        for s in seed_list
    ]
    out = run_batch(
        specs,
        workers=workers,
        ray=ray,
        progress=progress,
        desc=f"{policy} on {scenario}",
        mp_context=mp_context,
    )
    return sorted(out, key=lambda r: r.seed)  # type: ignore[union-attr]
