"""Each GMP step on a small hand-checked case, dispatch, the Find Target re-plan through the
channel, and lost-agent re-planning."""

import numpy as np
import pytest
from swarmzoo.planners.gmp import GlobalMissionPlanner
from swarmzoo.planners.gmp_params import GmpParams
from swarmzoo.planners.gmp_plan import (
    arrange_mission_points,
    cluster_mission_zone,
    distribute_mission_points,
    generate_mission_points,
    plan_mission,
    sample_mission_zone,
)
from swarmzoo.planners.messages import AgentLost, Heartbeat, MissionAssigned, ObjectFound
from swarmzoo.planners.radio import Loopback
from swarmzoo.planners.strategies import PaperStrategy
from swarmzoo.planners.tasks import Inspect, Land, MoveToPoint, ReturnHome, Show, Takeoff


@pytest.fixture
def make_gmp(gmp_brief):
    """``make_gmp(mission, replan, **brief_kw)`` -> (brief, channel, GMP) on a lossless link."""

    def make(mission="explore", replan=False, **kw):
        b = gmp_brief(mission, **kw)
        ch = Loopback()
        return b, ch, GlobalMissionPlanner(b, ch, seed=0, replan_lost_agents=replan)

    return make


def test_sample_mission_zone_inside_zone_and_outside_inflated_obstacles(gmp_brief):
    b = gmp_brief()
    s = sample_mission_zone(b, 2000, np.random.default_rng(0), clearance=0.5)
    assert s.shape == (2000, 2)
    assert np.all((s >= 0) & (s <= [9.0, 10.0]))
    assert np.min(np.hypot(*(s - [4.5, 5.0]).T)) >= 0.7


def test_cluster_mission_zone_finds_two_blobs():
    rng = np.random.default_rng(1)
    a = rng.normal([2.0, 2.0], 0.1, (100, 2))
    c = rng.normal([7.0, 8.0], 0.1, (100, 2))
    cent, labels = cluster_mission_zone(np.vstack([a, c]), 2, rng)
    cent = cent[np.argsort(cent[:, 0])]
    np.testing.assert_allclose(cent, [a.mean(0), c.mean(0)], atol=1e-9)  # Eq. 2 at convergence
    assert len(set(labels[:100])) == 1 and len(set(labels[100:])) == 1 and labels[0] != labels[100]


def test_generate_mission_points_moves_centroid_out_of_obstacle(gmp_brief):
    b = gmp_brief()
    pts = generate_mission_points(np.array([[4.55, 5.0], [1.0, 1.0]]), b, clearance=0.5)
    assert np.hypot(*(pts[0] - [4.5, 5.0])) == pytest.approx(0.7, abs=1e-6)
    assert pts[0][0] > 4.5  # nearest free spot is on the side it was on
    np.testing.assert_array_equal(pts[1], [1.0, 1.0])  # free points untouched


def test_distribute_is_eq4_nearest_takeoff():
    pts = np.array([[1.0, 1.0], [9.0, 1.0], [2.0, 2.0], [8.0, 3.0], [4.9, 9.0]])
    labels = distribute_mission_points(pts, np.array([[0.0, 0.0], [10.0, 0.0]]))
    assert labels.tolist() == [0, 1, 0, 1, 0]


def test_arrange_is_nearest_neighbour_chain_from_takeoff():
    pts = np.array([[3.0, 0.0], [1.0, 0.0], [5.0, 5.0], [2.0, 0.0], [9.0, 0.0]])
    labels = np.array([0, 0, 1, 0, 1])
    routes = arrange_mission_points(pts, labels, np.array([[0.0, 0.0], [10.0, 0.0]]))
    assert routes[0].tolist() == [1, 3, 0]  # 1 m, then 2 m, then 3 m along x
    assert routes[1].tolist() == [4, 2]


def test_plan_mission_paper_strategy_is_steps_4_then_5(gmp_brief):
    b = gmp_brief()
    plan = plan_mission(b, PaperStrategy(), np.random.default_rng(3))
    labels = distribute_mission_points(plan.mission_points, b.takeoff_points)
    expect = arrange_mission_points(plan.mission_points, labels, b.takeoff_points)
    assert [r.tolist() for r in plan.routes] == [r.tolist() for r in expect]
    assert sorted(np.concatenate(plan.routes).tolist()) == list(range(6))
    # S = clip(K * 20, 400, 100000) = clip(120, ...) = 400 samples.
    assert plan.samples.shape == (400, 2) and plan.labels.shape == (400,)
    for agent, route in zip(b.agents, plan.routes):
        assert plan.missions[agent].point_ids() == route.tolist()
    # Same seed, same plan; another seed, another plan.
    again = plan_mission(b, PaperStrategy(), np.random.default_rng(3))
    np.testing.assert_array_equal(again.mission_points, plan.mission_points)
    other = plan_mission(b, PaperStrategy(), np.random.default_rng(4))
    assert not np.allclose(other.mission_points, plan.mission_points)


def _heartbeat(gmp, ch, agent, now, done, mid=None, pos=None):
    mid = gmp.assigned[agent].mission_id if mid is None else mid
    pos = pos if pos is not None else (*gmp.brief.takeoff_point(agent), 1.3)
    ch.send(Heartbeat(agent, "gcs", now, tuple(pos), mid, done), now)


def test_dispatch_and_resend_until_heartbeat_confirms(make_gmp):
    _b, ch, gmp = make_gmp()
    gmp.send_missions(0.0)
    got = ch.receive("uav_0", 0.0)
    assert len(got) == 1 and isinstance(got[0], MissionAssigned)
    assert got[0].mission == gmp.assigned["uav_0"]
    assert len(ch.receive("uav_1", 0.0)) == 1
    _heartbeat(gmp, ch, "uav_1", 0.5, 0)  # uav_1 confirms, uav_0 stays silent
    gmp.step(1.5)
    assert len(ch.receive("uav_0", 1.5)) == 1  # re-sent
    assert ch.receive("uav_1", 1.5) == []  # confirmed: not re-sent


def test_visited_points_from_heartbeat_progress(make_gmp):
    _b, ch, gmp = make_gmp()
    gmp.send_missions(0.0)
    route = gmp.assigned["uav_0"].point_ids()
    # Takeoff, Hover, MoveToPoint(p0) done but its scan not yet: p0 not visited.
    _heartbeat(gmp, ch, "uav_0", 1.0, 3)
    gmp.step(1.0)
    assert route[0] not in gmp.visited
    _heartbeat(gmp, ch, "uav_0", 2.0, 4)
    gmp.step(2.0)
    assert route[0] in gmp.visited and gmp.remaining_points("uav_0") == route[1:]


def test_object_found_replans_finder_and_others(make_gmp):
    b, ch, gmp = make_gmp("find_target")
    gmp.send_missions(0.0)
    for a in b.agents:
        ch.receive(a, 0.0)
    ch.send(ObjectFound("uav_1", "gcs", 5.0, (2.0, 7.0, 1.3), 0), 5.0)
    gmp.step(5.0)
    m1 = ch.receive("uav_1", 5.0)[0].mission
    m0 = ch.receive("uav_0", 5.0)[0].mission
    assert m1.mission_id == 1 and m0.mission_id == 1
    assert [type(t) for t in m1.tasks] == [Show, Inspect, ReturnHome, Land]
    assert m1.tasks[1].target == (2.0, 7.0, 1.3) and m1.tasks[2].home == (8.0, 0.5)
    assert [type(t) for t in m0.tasks] == [Takeoff, ReturnHome, Land]
    assert m0.tasks[1].home == (1.0, 0.5)
    assert not m0.monitor_events and not m1.monitor_events
    # A duplicate report does not re-plan again.
    ch.send(ObjectFound("uav_0", "gcs", 5.5, (2.1, 7.0, 1.3), 0), 5.5)
    gmp.step(5.5)
    assert gmp.assigned["uav_0"].mission_id == 1 and gmp.finder == "uav_1"


def test_lost_agent_points_go_to_survivors_when_replanning(make_gmp):
    _b, ch, gmp = make_gmp(replan=True, takeoff=((1.0, 0.5), (8.0, 0.5), (4.5, 9.5)))
    gmp.send_missions(0.0)
    lost_route = gmp.assigned["uav_2"].point_ids()
    assert lost_route, "the seed should give uav_2 some points"
    # uav_2 visits its first point, then falls silent; the others keep heartbeating.
    _heartbeat(gmp, ch, "uav_2", 1.0, 4)
    for t in np.arange(0.5, 8.0, 0.5):
        for a in ("uav_0", "uav_1"):
            _heartbeat(gmp, ch, a, float(t), 2)
        gmp.step(float(t))
    assert "uav_2" in gmp.lost
    owned = gmp.assigned["uav_0"].point_ids() + gmp.assigned["uav_1"].point_ids()
    assert set(lost_route[1:]) <= set(owned)  # unvisited ones re-assigned
    assert lost_route[0] not in owned  # the visited one is not flown again
    assert sorted(owned) == sorted(set(range(6)) - {lost_route[0]})
    new = [a for a in ("uav_0", "uav_1") if gmp.assigned[a].mission_id == 1]
    assert new and all(isinstance(gmp.assigned[a].tasks[0], Takeoff) for a in new)
    assert all(isinstance(gmp.assigned[a].tasks[-1], Land) for a in new)


def test_silent_agent_heard_again_is_taken_back(make_gmp):
    _b, ch, gmp = make_gmp(replan=True)
    gmp.send_missions(0.0)
    _heartbeat(gmp, ch, "uav_0", 0.5, 2)
    for t in np.arange(0.5, 7.0, 0.5):
        _heartbeat(gmp, ch, "uav_1", float(t), 2)
        gmp.step(float(t))
    assert "uav_0" in gmp.lost
    _heartbeat(gmp, ch, "uav_0", 7.0, 2)
    gmp.step(7.0)
    assert "uav_0" not in gmp.lost


def test_agent_lost_report_triggers_replan_and_paper_gmp_ignores_it(make_gmp):
    for replan in (True, False):
        _b, ch, gmp = make_gmp(replan=replan)
        gmp.send_missions(0.0)
        before = gmp.assigned["uav_0"].point_ids()
        ch.send(AgentLost("uav_1", "gcs", 1.0, "uav_1"), 1.0)
        _heartbeat(gmp, ch, "uav_0", 1.0, 2)
        gmp.step(1.0)
        gmp.step(10.0)  # long silence of everyone: only the re-planning GMP reacts
        if replan:
            assert "uav_1" in gmp.lost
            assert sorted(gmp.assigned["uav_0"].point_ids()) == list(range(6))
        else:
            assert not gmp.lost and gmp.assigned["uav_0"].point_ids() == before


def test_moves_target_mission_point_ids(make_gmp):
    _b, _ch, gmp = make_gmp()
    ids = []
    for m in gmp.assigned.values():
        moves = [t for t in m.tasks if isinstance(t, MoveToPoint)]
        assert moves, f"mission {m.mission_id} has no MoveToPoint: nothing would be checked"
        for t in moves:
            np.testing.assert_allclose(t.point[:2], gmp.plan.mission_points[t.point_id])
        ids += [t.point_id for t in moves]
    assert sorted(ids) == list(range(len(gmp.plan.mission_points))) == list(range(6))


def test_generate_mission_points_local_projection_matches_full_map(gmp_brief):
    # > 64 obstacles takes the neighbourhood path; it must agree with projecting on the full map.
    rng = np.random.default_rng(5)
    obs = np.column_stack([rng.uniform(1, 39, 150), rng.uniform(1, 39, 150), np.full(150, 0.2)])
    b = gmp_brief(zone_size=(40.0, 40.0), obstacles=obs)
    cent = np.vstack([obs[:20, :2] + 0.05, rng.uniform(0, 40, (50, 2))])
    pts = generate_mission_points(cent, b, clearance=0.5)
    from swarmzoo.planners.sampling import project_to_free

    np.testing.assert_allclose(pts, project_to_free(cent, obs, 0.5, (40.0, 40.0), 0.3), atol=1e-9)
    d = np.hypot(pts[:, None, 0] - obs[None, :, 0], pts[:, None, 1] - obs[None, :, 1])
    assert np.all(d >= 0.7 - 1e-9)


def test_plan_rejects_empty_swarm_zero_points_and_bad_params(gmp_brief):
    with pytest.raises(ValueError, match="n_mission_points"):
        plan_mission(gmp_brief(n_mission_points=0), PaperStrategy(), np.random.default_rng(0))
    with pytest.raises(ValueError, match="agents"):
        plan_mission(
            gmp_brief(takeoff=(), agents=(), takeoff_points=np.zeros((0, 2))),
            PaperStrategy(),
            np.random.default_rng(0),
        )
    for bad in (
        {"scan_steps": 0},
        {"hover_s": -1.0},
        {"cruise_speed_frac": 0.0},
        {"min_samples": 1.5},
    ):
        with pytest.raises(ValueError, match=next(iter(bad))):
            GmpParams(**bad)


def _silence(gmp, ch, talkers, t0, t1, done=2):
    """Only ``talkers`` heartbeat from t0 to t1 (every 0.5 s); the GMP steps each time."""
    for t in np.arange(t0, t1, 0.5):
        for a in talkers:
            _heartbeat(gmp, ch, a, float(t), done)
        gmp.step(float(t))


def test_falsely_lost_agent_still_gets_sent_home_on_object_found(make_gmp):
    # uav_0 is timed out (its heartbeats were lost), then uav_1 finds the target: uav_0 must
    # get its way home too, and get it re-sent once it is heard from again.
    _b, ch, gmp = make_gmp("find_target", replan=True)
    gmp.send_missions(0.0)
    _silence(gmp, ch, ["uav_1"], 0.5, 6.5)
    assert gmp.lost == {"uav_0"}
    ch.send(ObjectFound("uav_1", "gcs", 6.5, (2.0, 7.0, 1.3), 0), 6.5)
    gmp.step(6.5)
    home = gmp.assigned["uav_0"]
    assert [type(t) for t in home.tasks] == [Takeoff, ReturnHome, Land]
    ch.receive("uav_0", 6.5)  # (that send was lost, say)
    _heartbeat(gmp, ch, "uav_0", 8.0, 5, mid=0)  # alive, still on its old mission
    gmp.step(8.0)
    assert "uav_0" not in gmp.lost
    got = [x.mission for x in ch.receive("uav_0", 8.0) if isinstance(x, MissionAssigned)]
    assert got and got[-1] == home  # re-sent: unacknowledged and no longer lost


def test_false_alarm_never_gives_a_point_two_owners(make_gmp):
    b, ch, gmp = make_gmp(replan=True, takeoff=((1.0, 0.5), (8.0, 0.5), (4.5, 9.5)))
    gmp.send_missions(0.0)
    for victim in ("uav_2", "uav_0", "uav_2", "uav_1"):  # alarms one after another
        talkers = [a for a in b.agents if a != victim]
        t0 = max(gmp.last_seen.values()) + 0.5
        _silence(gmp, ch, talkers, t0, t0 + 6.0)
        assert victim in gmp.lost
        _heartbeat(gmp, ch, victim, t0 + 6.0, 2, mid=gmp.assigned[victim].mission_id)
        gmp.step(t0 + 6.0)
        assert not gmp.lost  # taken back
        routes = [gmp.remaining_points(a) for a in b.agents]
        flat = [p for r in routes for p in r]
        assert sorted(flat) == list(range(6))  # every point exactly once: none lost, no twins
