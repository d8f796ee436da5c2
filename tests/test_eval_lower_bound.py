"""The makespan lower bound: known values on synthetic inputs and validity against real paths."""

import math

import numpy as np
import pytest
from swarmzoo.eval import lower_bound as lb

CELL = 0.25


def test_kinematics_time_and_distance_are_inverse():
    kin = lb.Kinematics(speed=1.0, accel=2.0)
    # Ramp phase: 0.25 m in 0.5 s; after it one metre per second.
    assert kin.time_for(0.25) == pytest.approx(0.5)
    assert kin.time_for(10.0) == pytest.approx(10.25)
    for d in (0.0, 0.1, 0.25, 3.0, 40.0):
        assert kin.distance_in(kin.time_for(d)) == pytest.approx(d)
    assert lb.Kinematics(speed=2.0).time_for(10.0) == pytest.approx(5.0)
    # Continuous, ending at rest: 0.5 s up, 0.5 s down, 9.5 m cruise.
    assert kin.landing(0.0).time_for(10.0) == pytest.approx(10.5)
    assert kin.landing(0.0).distance_in(10.5) == pytest.approx(10.0, abs=1e-6)


def test_discrete_kinematics_match_the_env_tracker():
    kin = lb.Kinematics(speed=1.0, accel=2.0, dt=0.1)
    # Step speeds 0.2, 0.4, ..., 1.0: 0.3 m in the first 5 steps, then 0.1 m per step.
    assert kin.distance_in(0.5) == pytest.approx(0.3)
    assert kin.time_for(0.3) == pytest.approx(0.5)
    assert kin.time_for(10.0) == pytest.approx(10.2)
    # Landing (last steps at most 0.2, 0.4, 0.6, 0.8 m/s) costs 0.2 m: two more steps.
    assert kin.landing(0.2).time_for(10.0) == pytest.approx(10.4)
    # Simulate the tracker at full command: the bound's time is exactly when it gets there.
    v, x, k = 0.0, 0.0, 0
    while x < 7.77:
        v = min(1.0, v + 2.0 * 0.1)
        x += v * 0.1
        k += 1
    assert kin.time_for(7.77) == pytest.approx(k * 0.1)
    with pytest.raises(ValueError, match="speed"):
        lb.Kinematics(speed=0.0)


def test_find_target_bound_known_value():
    kin = lb.Kinematics(speed=1.0)
    depots = np.array([[0.0, 0.0], [30.0, 0.0]])
    b = lb.find_target_bound(depots, np.array([10.0, 0.0, 1.3]), 3.0, 0.5, kin)
    # Nearest drone: 7 m out to detection range, 6.5 m back into the home radius.
    assert b.value_s == pytest.approx(13.5)
    assert b.time_to_find_s == pytest.approx(7.0)
    # Target inside everyone's detection range: nothing to fly.
    near = lb.find_target_bound(depots, np.array([1.0, 0.0]), 3.0, 0.5, kin)
    assert near.value_s == 0.0


def test_required_cells():
    assert lb.required_cells(100, 0.95) == 95
    assert lb.required_cells(101, 0.95) == 96
    assert lb.required_cells(20, 1.0) == 20
    with pytest.raises(ValueError, match="goal"):
        lb.required_cells(10, 1.5)


def test_sweep_is_the_farthest_cell_in_a_strip():
    # A 10 x 1 m strip, one drone at its left end, every cell needed: the last cell's centre
    # (x = 9.875) must come within R_c of the drone.
    free = np.ones((4, 40), dtype=bool)
    kin = lb.Kinematics(speed=1.0)
    b = lb.explore_bound(np.array([[0.0, 0.5]]), free, CELL, 1.0, 1.0, kin)
    r_c = 1.0 + CELL * math.sqrt(2) / 2
    far = math.hypot(9.875, 0.375) - r_c
    # Binned at 5 cm (at most two bins low), never above the exact value.
    assert far - 0.1 - 1e-9 <= b.components["sweep"] <= far
    assert b.value_s >= b.components["mst"]


def test_sweep_is_the_swath_area_in_a_big_square():
    # 20 x 20 m, one drone in the middle, 1 m range: the swath area dominates the reach.
    free = np.ones((80, 80), dtype=bool)
    kin = lb.Kinematics(speed=1.0)
    b = lb.explore_bound(np.array([[10.0, 10.0]]), free, CELL, 1.0, 1.0, kin)
    r_sweep = 1.0 + CELL * math.sqrt(2)
    area_bound = (400.0 - math.pi * r_sweep**2) / (2 * r_sweep)
    assert area_bound - 0.1 - 1e-9 <= b.value_s <= area_bound
    assert b.value_s > math.hypot(10, 10)


def test_mst_known_values_with_and_without_skips():
    depots = np.array([[0.0, 0.0]])
    centres = np.array([[20.0, 0.0], [40.0, 0.0], [60.0, 0.0]])
    # 19 m to the first patch, then 18 m between patches (shrunk by 2 x reach = 2 m).
    assert lb.mst_distance(depots, centres, 1.0, 0.0, 0) == pytest.approx(55.0)
    # One single-cell patch may be skipped: the best plan skips the last one (19 + 18).
    assert lb.mst_distance(depots, centres, 1.0, 0.0, 1) == pytest.approx(37.0)
    assert lb.mst_distance(depots, centres, 1.0, 0.0, 3) == 0.0


def _covered(free: np.ndarray, paths: list[np.ndarray], rng_m: float) -> np.ndarray:
    """Cells whose centre lies within ``rng_m`` of some path (dense samples along each)."""
    centres = lb.cell_centres(free, CELL)
    seen = np.zeros(len(centres), dtype=bool)
    for p in paths:
        seg_len = np.linalg.norm(np.diff(p, axis=0), axis=1)
        pts = [p[0]]
        for a, b, L in zip(p[:-1], p[1:], seg_len):
            n = max(1, math.ceil(L / 0.05))
            pts.extend(a + (b - a) * t for t in np.linspace(0, 1, n + 1)[1:])
        pts = np.asarray(pts)
        for chunk in np.array_split(pts, max(1, len(pts) // 400)):
            d = np.linalg.norm(centres[:, None, :] - chunk[None, :, :], axis=2).min(axis=1)
            seen |= d <= rng_m
    return seen


def _strip_paths(depots: np.ndarray, w: float, h: float, rng_m: float) -> list[np.ndarray]:
    """Each drone flies to its own vertical strip and sweeps it boustrophedon."""
    n = len(depots)
    lane = 1.9 * rng_m
    paths = []
    for k, d in enumerate(depots):
        x0, x1 = k * w / n, (k + 1) * w / n
        pts = [d]
        ys = np.arange(min(rng_m * 0.9, h / 2), h, lane)
        for i, y in enumerate(ys):
            xs = (x0 + 0.5, x1 - 0.5) if i % 2 == 0 else (x1 - 0.5, x0 + 0.5)
            pts += [np.array([xs[0], y]), np.array([xs[1], y])]
        paths.append(np.asarray(pts))
    return paths


@pytest.mark.parametrize("seed", range(6))
def test_bound_never_exceeds_a_feasible_sweep(seed):
    rng = np.random.default_rng(seed)
    w, h = float(rng.integers(6, 14)), float(rng.integers(6, 14))
    free = np.ones((int(h / CELL), int(w / CELL)), dtype=bool)
    n = int(rng.integers(1, 4))
    depots = rng.uniform([0, 0], [w, h], size=(n, 2))
    kin = lb.Kinematics(speed=1.0, accel=2.0)
    rng_m = 1.5
    paths = _strip_paths(depots, w, h, rng_m)
    frac = _covered(free, paths, rng_m).mean()
    makespan = max(kin.time_for(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) for p in paths)
    for goal in (0.9, frac):
        b = lb.explore_bound(depots, free, CELL, rng_m, min(goal, frac), kin)
        assert 0.0 < b.value_s <= makespan + 1e-9


def test_bound_never_exceeds_a_direct_find():
    rng = np.random.default_rng(0)
    kin = lb.Kinematics(speed=1.0, accel=2.0)
    for _ in range(50):
        depots = rng.uniform(0, 20, size=(3, 2))
        target = rng.uniform(0, 20, size=2)
        b = lb.find_target_bound(depots, target, 3.0, 0.5, kin)
        # Feasible plan: the nearest drone flies to the target's range edge and straight back.
        d = np.linalg.norm(depots - target, axis=1).min()
        out = max(d - 3.0, 0.0)
        assert b.value_s <= kin.time_for(2 * out) + 1e-9
        assert b.time_to_find_s <= b.value_s


# ---- validity against the scripted policies' achieved mission times -----------------------------

# The tightest policies seen per scenario family (lawnmower on Explore is within ~1.4x).
VALIDITY_CASES = [
    ("lawnmower", "find_target_9x10"),
    ("lawnmower", "find_target_20x20"),
    ("lawnmower", "explore_20x30"),
    ("auction_minmax", "explore_20x30_failure"),  # re-auctions the lost drone's points
    ("gmp_minmax", "find_target_20x20_random_target"),
    ("gmp_minmax", "explore_20x30_clustered"),
    ("auction_minmax", "find_target_20x20_clustered"),
    ("gmp_paper", "find_target_9x10_random_target"),
    ("auction_minmax_flyby", "find_target_20x20_clustered"),  # the fastest scripted planners
    ("auction_minmax_flyby", "explore_20x30"),
]


@pytest.mark.parametrize("policy,scenario", VALIDITY_CASES)
def test_bound_never_exceeds_a_scripted_policy(policy, scenario):
    from swarmzoo.eval.runner import run_many

    recs = run_many(policy, scenario, [7, 8], workers=1, progress=False)
    ok = [r for r in recs if r.success]
    assert ok, f"{policy} did not succeed on {scenario}; nothing to compare"
    for r in ok:
        assert r.lower_bound_s >= 0.0
        assert r.lower_bound_s <= r.mission_time_s + 1e-9, r
        if math.isfinite(r.time_to_find_s):
            assert r.time_to_find_s <= r.mission_time_s
