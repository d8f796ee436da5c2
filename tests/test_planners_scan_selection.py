"""Coverage-aware scan selection (`swarmzoo.planners.scan_selection`), targeted looks in the AMP,
deferred scans in the task list, and the `auction_minmax_flyby` policy end to end."""

import math

import numpy as np
import pytest
from swarmzoo.baselines.registry import make_team
from swarmzoo.baselines.scripted import gmp_team
from swarmzoo.envs import uav_swarm_v2
from swarmzoo.planners.gmp_params import GmpParams
from swarmzoo.planners.gmp_plan import generate_tasks, plan_mission
from swarmzoo.planners.paths import PathPlanner
from swarmzoo.planners.scan_selection import (
    CoveragePredictor,
    best_look,
    leg_poses,
    select_scans,
)
from swarmzoo.planners.strategies import AuctionMinMaxStrategy
from swarmzoo.planners.tasks import Land, Mission, MoveToPoint, Takeoff, TurnInYaw


def _brief(scenario, seed=0):
    env = uav_swarm_v2.parallel_env(scenario=scenario)
    env.reset(seed=seed)
    return env.unwrapped.brief


def _plan(brief, seed=0):
    params = GmpParams(scan_selection="coverage")
    plan = plan_mission(brief, AuctionMinMaxStrategy(), np.random.default_rng(seed), params, seed)
    planner = PathPlanner(
        brief.obstacles, brief.zone_size, brief.drone_radius_m + params.clearance_margin_m
    )
    return plan, planner


def _look_poses(point, item, arrival):
    """Poses a look visits: the start yaw, then every 5° of the sweep (a full turn: 72 yaws)."""
    if item is True:
        yaws = np.linspace(0.0, 2 * math.pi, 72, endpoint=False)
    else:
        n = max(2, int(abs(item.angle_rad) / math.radians(5)) + 1)
        yaws = item.start_yaw_rad + np.linspace(0.0, item.angle_rad, n)
    return np.repeat(np.asarray(point)[None, :], len(yaws), axis=0), yaws


def test_predicted_coverage_of_the_chosen_scans_meets_the_target():
    brief = _brief("explore_20x30")
    plan, planner = _plan(brief)
    items = plan.scan
    pts = plan.mission_points
    assert len(items) == len(pts)
    n_scanned = sum(x is not False for x in items)
    assert 0 < n_scanned < len(pts)  # some points are flown through, some are not
    # Replay legs and looks in the predictor (with the same range margin as the selection).
    pred = CoveragePredictor(brief, range_margin_m=0.25)
    leg_pos, leg_yaw, arrival, _ = leg_poses(brief, pts, plan.routes, planner)
    pos, yaw = [leg_pos], [leg_yaw]
    for i, item in enumerate(items):
        if item is not False:
            p, y = _look_poses(pts[i], item, arrival[i])
            pos.append(p)
            yaw.append(y)
    seen = pred.seen(np.vstack(pos), np.concatenate(yaw))
    # Everything every full scan could reach, for the cap on the target.
    all_pos = [leg_pos] + [_look_poses(p, True, 0.0)[0] for p in pts]
    all_yaw = [leg_yaw] + [_look_poses(p, True, 0.0)[1] for p in pts]
    reachable = pred.seen(np.vstack(all_pos), np.concatenate(all_yaw))
    target = min((brief.coverage_goal + 0.03) * pred.n_free, 0.99 * len(reachable))
    assert len(seen) >= target - 0.002 * pred.n_free  # 5° replay steps vs 10° planning headings


def test_best_look_sees_every_fresh_cell_and_is_shorter_than_a_full_turn():
    brief = _brief("find_target_20x20")
    pred = CoveragePredictor(brief)
    # A point in the open; the fresh cells are those east of it (a quarter of the disk).
    p = np.array([10.0, 10.0])
    for q in ([10.0, 10.0], [9.0, 9.0], [11.0, 11.0]):
        assert np.min(np.hypot(*(brief.obstacles[:, :2] - q).T)) > 0  # sanity: real brief
    disk = pred.seen(
        np.repeat(p[None], 36, axis=0), np.linspace(0, 2 * math.pi, 36, endpoint=False)
    )
    xy = pred.centres(disk)
    ang = np.arctan2(xy[:, 1] - p[1], xy[:, 0] - p[0])
    fresh = disk[np.abs(ang) < math.radians(45)]
    assert len(fresh) > 20
    sees_any = pred.seen(
        np.repeat(p[None], 72, axis=0), np.linspace(0, 2 * math.pi, 72, endpoint=False)
    )

    def seen_by(start, sweep):
        if math.isnan(start):
            return sees_any
        n = max(2, int(abs(sweep) / math.radians(5)) + 1)
        return pred.seen(np.repeat(p[None], n, axis=0), start + np.linspace(0.0, sweep, n))

    start, sweep = best_look(pred, p, fresh, arrival_yaw=math.pi / 2, departure_yaw=math.nan)
    assert math.isfinite(start) and abs(sweep) < math.pi  # far less than a full turn
    assert np.isin(fresh[np.isin(fresh, sees_any)], seen_by(start, sweep)).all()
    # Fresh cells all around: a full turn (or a sweep that still sees all of them).
    start, sweep = best_look(pred, p, disk, arrival_yaw=0.0)
    assert abs(sweep) >= math.radians(270)
    assert np.isin(disk, seen_by(start, sweep)).all()
    start, sweep = best_look(pred, p, disk, arrival_yaw=0.0, departure_yaw=0.0)
    assert math.isnan(start) and sweep == pytest.approx(2 * math.pi)  # nothing beats it


def test_select_scans_scans_everything_useful_when_nothing_is_flown():
    # One point per drone at its takeoff point: the legs see nothing, so every point with
    # unseen cells around it is scanned in full.
    brief = _brief("find_target_9x10")
    pts = np.asarray(brief.takeoff_points, dtype=np.float64) + 0.01
    routes = [np.array([i]) for i in range(len(pts))]
    planner = PathPlanner(brief.obstacles, brief.zone_size, brief.drone_radius_m + 0.2)
    c = select_scans(brief, pts, routes, planner, targeted=False)
    assert c.scan.all() and np.all(c.sweep == pytest.approx(2 * math.pi))
    with pytest.raises(ValueError, match="min_gain_frac"):
        select_scans(brief, pts, routes, planner, min_gain_frac=1.5)
    with pytest.raises(ValueError, match="range_margin_m"):
        select_scans(brief, pts, routes, planner, range_margin_m=10.0)


def test_deferred_scans_fly_out_first_and_report_points_with_their_scan():
    brief = _brief("find_target_9x10")
    pts = np.array([[2.0, 2.0], [4.0, 4.0], [6.0, 6.0]])
    look = TurnInYaw(1.0, 1, 0.0, 0.5)
    tasks = generate_tasks(
        pts, [7, 8, 9], brief, GmpParams(), scan=[True, False, look], defer_scans=True
    )
    moves = [(t.point[:2], t.point_id) for t in tasks if isinstance(t, MoveToPoint)]
    assert moves == [
        ((2.0, 2.0), -1),
        ((4.0, 4.0), 8),
        ((6.0, 6.0), -1),
        ((6.0, 6.0), 9),
        ((2.0, 2.0), 7),
    ]
    turns = [t for t in tasks if isinstance(t, TurnInYaw)]
    assert turns[0] is look and turns[1].angle_rad == pytest.approx(2 * math.pi)
    # In place (not deferred): each scan follows its point.
    tasks = generate_tasks(pts, [7, 8, 9], brief, GmpParams(), scan=[True, False, look])
    kinds = [type(t).__name__ for t in tasks[2:]]
    assert kinds == ["MoveToPoint", "TurnInYaw", "MoveToPoint", "MoveToPoint", "TurnInYaw", "Land"]
    with pytest.raises(ValueError, match="one per point"):
        generate_tasks(pts, [7, 8, 9], brief, GmpParams(), scan=[True, False])
    with pytest.raises(ValueError, match="one per point"):
        generate_tasks(pts, [7, 8, 9], brief, GmpParams(), scan=[True, False, "yes"])
    with pytest.raises(ValueError, match="one per point"):
        generate_tasks(pts, [7, 8, 9], brief, GmpParams(), scan=None)
    with pytest.raises(ValueError, match="2 point ids for 3 points"):
        generate_tasks(pts, [7, 8], brief, GmpParams())


@pytest.mark.parametrize("sweep", [-1.0, 1.0, 0.0, 4.0])
def test_amp_targeted_look_faces_the_start_yaw_then_turns_the_sweep(sweep, amp_harness):
    # The drone starts at yaw 0; the look faces 2.0 rad first, then turns `sweep` from there
    # (the same direction as the alignment for sweep > 0: the tolerances must not add up).
    m = Mission(0, (Takeoff(1.3), TurnInYaw(sweep, 1, 0.0, 2.0), Land()))
    _b, _ch, amp, drone = amp_harness.setup(m)
    t = amp_harness.run(amp, drone, 0.0, 20.0, until=lambda: amp.task_index >= 1)
    yaws = []
    t0 = t
    while amp.task_index == 1 and t < t0 + 20.0:
        drone.apply(amp.step(drone.obs(), t))
        yaws.append(drone.yaw)
        t = round(t + 0.1, 6)

    def off(a, b):
        return abs((a - b + math.pi) % (2 * math.pi) - math.pi)

    assert amp.task_index == 2
    assert min(off(y, 2.0) for y in yaws) < 0.13  # faced the start yaw
    assert off(yaws[-1], 2.0 + sweep) < 0.13  # ended the sweep from the start yaw
    # The whole sweep was turned after the start yaw was reached.
    k = next(i for i, y in enumerate(yaws) if off(y, 2.0) < 0.13)
    turned = sum(
        (b - a + math.pi) % (2 * math.pi) - math.pi for a, b in zip(yaws[k:-1], yaws[k + 1 :])
    )
    assert abs(turned - sweep) < 0.25
    with pytest.raises(ValueError, match="start_yaw_rad"):
        TurnInYaw(1.0, 1, 0.0, math.nan)


def test_gmp_params_and_policy_reject_a_contradictory_scan_selection():
    with pytest.raises(ValueError, match="scan_selection"):
        GmpParams(scan_selection="some")
    with pytest.raises(ValueError, match="scan_min_gain_frac"):
        GmpParams(scan_min_gain_frac=-0.1)
    with pytest.raises(ValueError, match="contradicts"):
        make_team("gmp_paper", gmp_params=GmpParams(scan_selection="coverage"))
    with pytest.raises(ValueError, match="contradicts"):
        make_team("auction_minmax_flyby", gmp_params=GmpParams(scan_selection="all"))
    env = uav_swarm_v2.parallel_env("explore_20x30", packets=True)
    obs, _ = env.reset(seed=0)

    def params(team):
        station = team.party("gcs", 0)
        station.reset(env.brief, obs["gcs"], {})
        return station.gmp.params

    p = params(make_team("auction_minmax_flyby", gmp_params=GmpParams(inspect_s=1.0)))
    assert p.scan_selection == "coverage" and p.inspect_s == 1.0
    assert params(make_team("gmp_paper")).scan_selection == "all"
    with pytest.raises(ValueError, match="contradicts"):
        make_team("lawnmower", gmp_params=GmpParams(scan_selection="coverage"))
    with pytest.raises(ValueError, match="never scan"):
        gmp_team("x", sweep_spacing=3.5, gmp_params=GmpParams(scan_selection="coverage"))


@pytest.fixture
def _episode(play):
    def run(name, scenario, seed):
        m, run, _env = play(name, scenario, seed)
        return m, run.parties["gcs"]

    return run


def test_flyby_beats_full_scans_on_explore_and_still_reaches_the_goal(_episode):
    m_fly, pol = _episode("auction_minmax_flyby", "explore_20x30", 3)
    m_full, _ = _episode("auction_minmax", "explore_20x30", 3)
    assert m_fly["success"] and m_fly["collisions"] == 0
    assert m_fly["coverage"] >= 0.95
    assert m_fly["time_s"] < 0.9 * m_full["time_s"]
    n_turns = sum(
        isinstance(t, TurnInYaw) for mi in pol.gmp.plan.missions.values() for t in mi.tasks
    )
    assert n_turns < len(pol.gmp.plan.mission_points)


def test_flyby_finds_the_target_and_is_deterministic(_episode):
    a, _ = _episode("auction_minmax_flyby", "find_target_20x20_clustered", 5)
    b, _ = _episode("auction_minmax_flyby", "find_target_20x20_clustered", 5)
    assert a["success"] and a == b


def _scans_after_moves(mission):
    """{point id: the task after its MoveToPoint} for the points a mission reports."""
    out = {}
    for i, t in enumerate(mission.tasks):
        if isinstance(t, MoveToPoint) and t.point_id >= 0:
            out[t.point_id] = mission.tasks[i + 1] if i + 1 < len(mission) else None
    return out


@pytest.mark.parametrize("scenario", ["explore_20x30", "find_target_20x20"])
def test_handed_over_points_keep_a_full_scan_through_later_replans(scenario):
    from swarmzoo.planners.gmp import GlobalMissionPlanner
    from swarmzoo.planners.radio import Loopback

    brief = _brief(scenario, seed=3)
    ch = Loopback()
    gmp = GlobalMissionPlanner(
        brief,
        ch,
        AuctionMinMaxStrategy(),
        seed=3,
        params=GmpParams(scan_selection="coverage"),
        replan_lost_agents=True,
    )
    agents = list(brief.agents)
    handed = set()
    for k, lost in enumerate(agents[-2:]):
        before = {
            p
            for a in agents
            if a not in gmp.lost and a != lost
            for p in gmp.assigned[a].point_ids()
        }
        gmp.replan_lost_agent(lost, float(k + 1), "test")
        handed |= {
            p for a in agents if a not in gmp.lost for p in gmp.assigned[a].point_ids()
        } - before
    assert handed and handed <= gmp.full_scan
    for a in agents:
        if a in gmp.lost:
            continue
        mission = gmp.assigned[a]
        after = _scans_after_moves(mission)
        for p in handed & set(after):
            t = after[p]
            assert isinstance(t, TurnInYaw) and t.start_yaw_rad is None
            assert t.angle_rad == pytest.approx(2 * math.pi)
        if scenario == "find_target_20x20" and mission.mission_id > 0:
            # Re-planned search missions still fly out first and scan on the way back.
            kinds = [type(t).__name__ for t in mission.tasks]
            if "TurnInYaw" in kinds:
                first_turn = kinds.index("TurnInYaw")
                # (the task just before the first turn is the way back's first point)
                outbound = [
                    t for t in mission.tasks[: first_turn - 1] if isinstance(t, MoveToPoint)
                ]
                assert all(t.point_id == -1 or t.point_id not in gmp.full_scan for t in outbound)
