"""Paper fidelity (see planners/FIDELITY.md): ``gmp_paper``'s message discipline, given-up
mission points, the paper's whole-zone sampling, and the camera options (defaults = the v1
sensor)."""

from __future__ import annotations

import collections
import dataclasses
import math

import numpy as np
import pytest
from swarmzoo.baselines.registry import make_team
from swarmzoo.envs import uav_swarm_v2
from swarmzoo.envs.brief import CameraModel
from swarmzoo.envs.camera import TargetCamera
from swarmzoo.envs.lidar import CircleIndex
from swarmzoo.envs.scenario_registry import load_scenario
from swarmzoo.envs.sensors import SensorSuite
from swarmzoo.planners import messages as m
from swarmzoo.planners.amp import AgentMissionPlanner, AmpParams
from swarmzoo.planners.codec import KIND_NAMES
from swarmzoo.planners.gmp import GlobalMissionPlanner
from swarmzoo.planners.gmp_params import GmpParams
from swarmzoo.planners.gmp_plan import plan_mission, sample_mission_zone
from swarmzoo.planners.paths import PathPlanner
from swarmzoo.planners.radio import Loopback
from swarmzoo.planners.strategies import PaperStrategy
from swarmzoo.planners.tasks import Hover, Mission, MoveToPoint, Takeoff, TurnInYaw

PAPER = GmpParams(protocol="paper")


def run_counted(play, policy, scenario, seed, **overrides):
    """One episode; what the drones and the station sent, by message kind, counted at the env's
    channel (packets, by their kind byte) and, for the station's missions, at its radio."""
    met, run, env = play(policy, scenario, seed, **overrides)
    by_kind = {KIND_NAMES[k]: v for k, v in env.channel_stats().sent_by_kind.items()}
    amp = {k: v for k, v in by_kind.items() if k != "MissionAssigned"}
    gmp = dict(run.parties["gcs"].radio.sent)
    assert by_kind.get("MissionAssigned", 0) >= gmp.get("MissionAssigned", 0)
    return met, run.parties["gcs"], amp, gmp


# --- 1. message discipline ---------------------------------------------------------------------
def test_gmp_paper_speaks_only_when_the_paper_says_so(play):
    met, pol, amp, gmp = run_counted(play, "gmp_paper", "find_target_20x20", 0)
    assert met["success"]
    n = pol.brief.n_agents
    assert "Heartbeat" not in amp and "MissionRequest" not in amp and "AgentLost" not in amp
    assert amp["AgentAvailable"] == n  # the start-up exchange, once each (no loss)
    assert amp["ObjectFound"] == 1
    # One TaskCompleted per task executed, one acknowledgement per mission received.
    assert amp["MissionAck"] == gmp["MissionAssigned"] == 2 * n  # plan + Find Target re-plan
    assert amp["TaskCompleted"] > 2 * n
    assert set(amp) == {"AgentAvailable", "MissionAck", "TaskCompleted", "ObjectFound"}
    # Heartbeats stay in the re-planning variant (and it sends no paper-only messages).
    _, _, amp_r, _ = run_counted(play, "gmp_paper_replan", "find_target_20x20", 0)
    assert amp_r["Heartbeat"] > 10 * amp_r["TaskCompleted"] // 2
    assert "MissionAck" not in amp_r and "AgentAvailable" not in amp_r


def test_gmp_paper_plans_only_after_every_agent_reported_available(gmp_brief):
    b = gmp_brief()
    ch = Loopback(0.2)
    gmp = GlobalMissionPlanner(b, ch, seed=0, params=PAPER)
    gmp.send_missions(0.0)
    assert not gmp.dispatched and ch.pending() == 0  # nothing sent before the exchange
    ch.send(m.AgentAvailable("uav_0", "gcs", 0.0, (1.0, 0.5, 0.0)), 0.0)
    gmp.step(0.3)
    assert not gmp.dispatched and ch.pending("uav_0") == 0  # uav_1 has not reported yet
    ch.send(m.AgentAvailable("uav_1", "gcs", 0.3, (8.0, 0.5, 0.0)), 0.3)
    gmp.step(0.5)
    assert gmp.dispatched and ch.pending("uav_0") == ch.pending("uav_1") == 1
    # Re-sent until acknowledged: uav_1 acknowledges, uav_0's acknowledgement is lost.
    ch.send(m.MissionAck("uav_1", "gcs", 0.7, 0), 0.7)
    gmp.step(1.6)
    assert len(ch.receive("uav_0", 1.9)) == 2 and len(ch.receive("uav_1", 1.9)) == 1


def test_agent_that_never_reports_is_planned_without_after_the_timeout(gmp_brief):
    b = gmp_brief(takeoff=((1.0, 0.5), (8.0, 0.5), (4.5, 9.5)))
    ch = Loopback()
    gmp = GlobalMissionPlanner(
        b, ch, seed=0, params=dataclasses.replace(PAPER, availability_timeout_s=3.0)
    )
    gmp.send_missions(0.0)
    for a in ("uav_0", "uav_1"):
        ch.send(m.AgentAvailable(a, "gcs", 0.0, (*b.takeoff_point(a), 0.0)), 0.0)
    gmp.step(0.0)
    gmp.step(2.9)
    assert not gmp.dispatched
    gmp.step(3.0)
    assert gmp.dispatched
    owned = gmp.assigned["uav_0"].point_ids() + gmp.assigned["uav_1"].point_ids()
    assert sorted(owned) == list(range(6)) and len(gmp.assigned["uav_2"]) == 0
    assert len(gmp.plan.routes) == 3 and len(gmp.plan.routes[2]) == 0


def test_paper_protocol_refuses_lost_agent_replanning_and_mismatches(gmp_brief):
    with pytest.raises(ValueError, match="replan_lost_agents"):
        GlobalMissionPlanner(gmp_brief(), Loopback(), params=PAPER, replan_lost_agents=True)
    with pytest.raises(ValueError, match="protocol"):
        GmpParams(protocol="smoke_signals")
    with pytest.raises(ValueError, match="protocol"):
        AmpParams(protocol="smoke_signals")
    with pytest.raises(ValueError, match="availability_timeout_s"):
        GmpParams(availability_timeout_s=0.0)
    with pytest.raises(ValueError, match="amp_params.protocol"):
        make_team("gmp_paper", amp_params=AmpParams(protocol="heartbeat"))
    with pytest.raises(ValueError, match="gmp_params.protocol"):
        make_team("gmp_paper_replan", gmp_params=PAPER)
    for name, proto in (("gmp_paper", "paper"), ("auction_minmax", "heartbeat")):
        team = make_team(name)
        assert team.party("uav_0", 0).params.protocol == proto
        env = uav_swarm_v2.parallel_env("find_target_9x10", packets=True)
        obs, _ = env.reset(seed=0)
        station = team.party("gcs", 0)
        station.reset(env.brief, obs["gcs"], {})
        assert station.gmp.protocol == proto


def test_paper_amp_acknowledges_every_copy_and_never_heartbeats(gmp_brief):
    b = gmp_brief(mission="find_target", takeoff=((1.0, 1.0), (8.0, 1.0)))
    ch = Loopback()
    amp = AgentMissionPlanner(
        "uav_0",
        b,
        ch,
        PathPlanner(b.obstacles, b.zone_size, 0.5),
        params=AmpParams(protocol="paper"),
    )
    obs = np.zeros(b.obs_layout.size, dtype=np.float32)
    obs[b.obs_layout.slices["pos"]] = (1.0, 1.0, 0.0)
    obs[b.obs_layout.slices["flight_state"]] = (1, 0, 0, 0)
    mission = Mission(0, (Takeoff(1.3),))
    sent = []
    for k in range(31):  # 3 s
        t = round(0.1 * k, 6)
        if k in (12, 20):  # the GMP's first copy and a duplicate
            ch.send(m.MissionAssigned("gcs", "uav_0", t, mission), t)
        amp.step(obs, t)
        sent += [type(x).__name__ for x in ch.receive("gcs", t)]
    c = collections.Counter(sent)
    assert c["AgentAvailable"] == 2  # t = 0 and 1 s, while it had no mission
    assert c["MissionAck"] == 2 and "Heartbeat" not in c and "MissionRequest" not in c


# --- 2. given-up points ------------------------------------------------------------------------
def test_given_up_point_is_reported_failed_and_not_visited(gmp_brief):
    b = gmp_brief(mission="explore", takeoff=((1.0, 1.0), (8.0, 1.0)))
    ch = Loopback()
    amp = AgentMissionPlanner(
        "uav_0", b, ch, PathPlanner(b.obstacles, b.zone_size, 0.5), params=AmpParams(give_up_s=2.0)
    )
    far = MoveToPoint((8.0, 9.0, 1.3), 3)  # ~11 m away: cannot be reached in 2 s
    mission = Mission(0, (Takeoff(1.3), far, TurnInYaw(2 * math.pi, 4), Hover(0.2)))
    ch.send(m.MissionAssigned("gcs", "uav_0", 0.0, mission), 0.0)
    lay = b.obs_layout
    pos, yaw = np.array([1.0, 1.0, 0.0]), 0.0
    reports = []
    for k in range(400):
        t = round(0.1 * k, 6)
        o = np.zeros(lay.size, dtype=np.float32)
        o[lay.slices["pos"]] = pos
        o[lay.slices["yaw"]] = yaw
        o[lay.slices["flight_state"]] = (0, 1, 0, 0) if pos[2] > 0.05 else (1, 0, 0, 0)
        a = amp.step(o, t)
        pos = pos + np.array([a[0], a[1], a[2] * 0.7]) * 0.1
        pos[2] = max(pos[2], 0.0)
        yaw = yaw + a[3] * math.pi / 2 * 0.1
        reports += [x for x in ch.receive("gcs", t) if isinstance(x, m.TaskCompleted)]
        if len(reports) == 4:
            break
    assert [r.task_index for r in reports] == [0, 1, 2, 3]
    assert reports[1].failed and reports[1].point_id == 3 and reports[1].given_up == (1,)
    assert not reports[3].failed and reports[3].given_up == (1,)  # later reports repeat it
    # The GMP does not count the given-up point, even when the report of the failure itself
    # was lost and only a later one arrives.
    gmp = GlobalMissionPlanner(b, Loopback(), seed=0)
    later = Mission(
        7, (Takeoff(1.3), far, TurnInYaw(), MoveToPoint((2.0, 2.0, 1.3), 4), TurnInYaw())
    )
    gmp.history["uav_0"][7] = later
    gmp.channel.send(m.TaskCompleted("uav_0", "gcs", 9.0, 7, 4, -1, False, (1,)), 9.0)
    gmp.step(9.0)
    assert 3 not in gmp.visited and 4 in gmp.visited and gmp.failed_points == {3}


def test_replanning_gmp_hands_a_given_up_point_on(gmp_brief):
    b = gmp_brief(takeoff=((1.0, 0.5), (8.0, 0.5), (4.5, 9.5)))
    ch = Loopback()
    gmp = GlobalMissionPlanner(b, ch, seed=0, replan_lost_agents=True)
    gmp.send_missions(0.0)
    mis = gmp.assigned["uav_2"]
    route = mis.point_ids()
    assert len(route) >= 2
    first = next(i for i, t in enumerate(mis.tasks) if isinstance(t, MoveToPoint))
    # uav_2 gave its first point up, then scanned and finished its second one.
    done = first + 4
    ch.send(m.Heartbeat("uav_2", "gcs", 1.0, (4.5, 9.0, 1.3), 0, done, False, (first,)), 1.0)
    gmp.step(1.0)
    assert route[0] not in gmp.visited and route[1] in gmp.visited
    assert gmp.remaining_points("uav_2")[0] == route[0]
    ch.send(m.AgentLost("uav_2", "gcs", 2.0, "uav_2"), 2.0)
    gmp.step(2.0)
    owned = gmp.assigned["uav_0"].point_ids() + gmp.assigned["uav_1"].point_ids()
    assert route[0] in owned and route[1] not in owned  # unvisited: handed on; visited: not


# --- 3. sampling -------------------------------------------------------------------------------
def test_paper_sampling_draws_near_and_inside_obstacles_the_default_does_not(gmp_brief):
    b = gmp_brief()
    clearance = 0.5
    free = sample_mission_zone(b, 4000, np.random.default_rng(0), clearance)
    paper = sample_mission_zone(b, 4000, np.random.default_rng(0), clearance, "paper")
    d_free = np.hypot(*(free - [4.5, 5.0]).T)
    d_paper = np.hypot(*(paper - [4.5, 5.0]).T)
    assert d_free.min() >= 0.2 + clearance
    # 4000 uniform samples over 90 m^2: ~9.6 expected within 0.7 m, ~0.5 inside the 0.2 m disc.
    assert np.count_nonzero(d_paper < 0.2 + clearance) >= 3
    assert np.all((paper >= 0) & (paper <= [9.0, 10.0]))
    with pytest.raises(ValueError, match="sampling"):
        GmpParams(sampling="everywhere")
    p1 = plan_mission(b, PaperStrategy(), np.random.default_rng(3), GmpParams(sampling="paper"))
    p2 = plan_mission(b, PaperStrategy(), np.random.default_rng(3), GmpParams(sampling="paper"))
    np.testing.assert_array_equal(p1.mission_points, p2.mission_points)  # deterministic
    assert np.any(np.hypot(*(p1.samples - [4.5, 5.0]).T) < 0.2 + 0.5)
    # Mission points are still moved out of the inflated obstacle (step 3, both modes).
    gap = b.drone_radius_m + 0.2 + 0.2
    assert np.all(np.hypot(*(p1.mission_points - [4.5, 5.0]).T) >= gap - 1e-9)


# --- 4. camera options -------------------------------------------------------------------------
def _camera(**kw):
    return TargetCamera(CameraModel(**kw), CircleIndex(np.zeros((0, 3))))


def test_640_px_stream_halves_the_detection_range():
    full, half = CameraModel(), CameraModel(width_px=640, height_px=360)
    assert full.detection_range_m == pytest.approx(3.046, abs=1e-3)
    assert half.detection_range_m == pytest.approx(full.detection_range_m / 2)
    cam = _camera(width_px=640, height_px=360)
    yaw, act, tgt = np.zeros(2), np.ones(2, bool), np.array([0.0, 0.0, 1.3])
    pos = np.array([[-1.4, 0.0, 1.3], [-1.7, 0.0, 1.3]])
    assert cam.visible(pos, yaw, tgt, act).tolist() == [True, False]
    assert _camera().visible(pos, yaw, tgt, act).tolist() == [True, True]


def test_marker_behind_a_60_degree_viewing_limit_is_not_seen():
    cam = _camera(marker_facing_deg=0.0, max_view_angle_deg=60.0)  # the marker faces +x
    tgt = np.array([5.0, 5.0, 1.3])
    # Drones 2 m from the marker at 0°, 50°, 70°, 180° off its normal, each facing it.
    ang = np.radians([0.0, 50.0, 70.0, 180.0])
    pos = np.stack([5 + 2 * np.cos(ang), 5 + 2 * np.sin(ang), np.full(4, 1.3)], axis=1)
    yaw = np.arctan2(5 - pos[:, 1], 5 - pos[:, 0])
    act = np.ones(4, bool)
    assert cam.visible(pos, yaw, tgt, act).tolist() == [True, True, False, False]
    assert _camera().visible(pos, yaw, tgt, act).tolist() == [True] * 4  # default: any direction
    # The env may give a facing per target, overriding the camera's.
    assert cam.visible(pos, yaw, tgt, act, facing_rad=math.pi).tolist() == [False] * 3 + [True]
    with pytest.raises(ValueError, match="max_view_angle_deg"):
        CameraModel(max_view_angle_deg=120.0)
    with pytest.raises(ValueError, match="marker_facing_deg"):
        CameraModel(marker_facing_deg=float("nan"))


def test_detection_probability_falls_with_range_from_the_callers_generator():
    cam = _camera(sure_marker_px=70.0)  # p = 1 up to d_max / 2, then d_max / d - 1
    r = cam.range
    np.testing.assert_allclose(
        cam.detect_prob(np.array([0.4 * r, 0.5 * r, 0.75 * r, r])),
        [1.0, 1.0, 1 / 3, 0.0],
        atol=1e-9,
    )
    n = 4000
    pos = np.tile([[-0.75 * r, 0.0, 1.3]], (n, 1))
    args = (pos, np.zeros(n), np.array([0.0, 0.0, 1.3]), np.ones(n, bool))
    seen = cam.visible(*args, rng=np.random.default_rng(1))
    assert abs(seen.mean() - 1 / 3) < 0.03
    again = cam.visible(*args, rng=np.random.default_rng(1))
    np.testing.assert_array_equal(seen, again)  # same generator state, same draws
    with pytest.raises(ValueError, match="sure_marker_px"):
        cam.visible(*args)  # a probabilistic camera needs the env's generator
    with pytest.raises(ValueError, match="sure_marker_px"):
        CameraModel(sure_marker_px=20.0)  # must exceed min_marker_px


def test_position_noise_follows_the_pose_estimate_model():
    cam = _camera(position_noise_px=1.0)
    n = 20000
    pos = np.tile([[-3.0, 0.0, 1.3]], (n, 1))
    vis, rel = cam.observe(
        pos, np.zeros(n), np.array([0.0, 0.0, 1.3]), np.ones(n, bool), rng=np.random.default_rng(2)
    )
    assert vis.all()
    f, s = cam.camera.focal_px, cam.camera.marker_size_m
    err = rel - [3.0, 0.0, 0.0]
    assert err[:, 0].std() == pytest.approx(9 / (f * s), rel=0.05)  # along the line of sight
    assert err[:, 1].std() == pytest.approx(3 / f, rel=0.05)  # across it
    _, exact = _camera().observe(pos[:2], np.zeros(2), np.array([0.0, 0.0, 1.3]), np.ones(2, bool))
    np.testing.assert_array_equal(exact, [[3.0, 0.0, 0.0]] * 2)  # default: exact, no draw
    with pytest.raises(ValueError, match="position_noise_px"):
        CameraModel(position_noise_px=-1.0)


def test_default_sensor_is_unchanged_and_needs_no_generator():
    s = SensorSuite((9.0, 10.0), np.array([[4.5, 5.0, 0.2]]), CameraModel(), 16, 4.0, 0.3)
    rng = np.random.default_rng(0)
    pos = rng.uniform([0, 0, 1.3], [9, 10, 1.3], (50, 3))
    yaw = rng.uniform(-math.pi, math.pi, 50)
    tgt = np.array([2.0, 7.0, 1.3])
    act = np.ones(50, bool)
    vis = s.target_visible(pos, yaw, tgt, act)
    vis2, rel = s.target_observation(pos, yaw, tgt, act)
    assert vis.any() and s.camera_is_deterministic
    np.testing.assert_array_equal(vis, vis2)
    np.testing.assert_array_equal(rel[vis], (tgt - pos)[vis])
    assert np.all(rel[~vis] == 0)


def test_harsh_camera_scenario_file_sets_the_options():
    cfg = load_scenario("find_target_20x20_harsh_camera")
    cam = cfg.physics.camera
    assert (cam.width_px, cam.height_px) == (640, 360)
    assert cam.max_view_angle_deg == 60.0 and cam.marker_facing_deg == 0.0
    assert cam.detection_range_m == pytest.approx(1.523, abs=1e-3)
    base = load_scenario("find_target_20x20")
    assert base.physics.camera == CameraModel()  # the Table I file keeps the default camera
    assert (cfg.zone, cfg.n_agents, cfg.target) == (base.zone, base.n_agents, base.target)
    with pytest.raises(ValueError, match="max_view_angle_deg"):
        load_scenario("find_target_20x20", camera={"max_view_angle_deg": 0.0})
