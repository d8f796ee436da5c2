"""The AMP's state machine on hand-built observations: task completion, event break, new mission,
the retry protocol, and the path follower's separation and ramp-down."""

import math

import numpy as np
from swarmzoo.planners.amp import BROKEN, EXECUTING, FINISHED, IDLE
from swarmzoo.planners.flight_controller import PathFollower
from swarmzoo.planners.messages import (
    Heartbeat,
    MissionAssigned,
    MissionRequest,
    ObjectFound,
    TaskCompleted,
)
from swarmzoo.planners.tasks import (
    Hover,
    Inspect,
    Land,
    Mission,
    MoveToPoint,
    ReturnHome,
    Show,
    Takeoff,
    TurnInYaw,
)

MISSION = Mission(
    0,
    (Takeoff(1.3), Hover(0.5), MoveToPoint((5.0, 5.0, 1.3), 0), TurnInYaw(2 * math.pi, 4), Land()),
    frozenset({"target_detected"}),
)


def test_runs_tasks_in_order_reports_completion_and_lands(amp_harness):
    _b, ch, amp, drone = amp_harness.setup(MISSION)
    assert amp.state == IDLE
    completed = []
    t = 0.0
    for _ in range(600):
        drone.apply(amp.step(drone.obs(), t))
        t = round(t + 0.1, 6)
        for msg in ch.receive("gcs", t):
            if isinstance(msg, TaskCompleted):
                completed.append((msg.task_index, round(t, 1)))
        if amp.state == FINISHED:
            break
    assert amp.state == FINISHED and drone.state == "landed"
    assert [i for i, _ in completed] == [0, 1, 2, 3, 4]  # sequential, each exactly once
    assert np.hypot(*(drone.pos[:2] - [5.0, 5.0])) < 0.25  # landed at its mission point
    times = [t for _, t in completed]
    assert times[1] - times[0] >= 0.5 - 1e-6  # hover lasted its duration
    assert times[3] - times[2] >= 3.5  # 360 deg at pi/2 rad/s takes >= 4 s (minus a tolerance)


def test_task_not_completed_before_goal_reached(amp_harness):
    m = Mission(0, (Takeoff(1.3), MoveToPoint((8.0, 9.0, 1.3), 0), Land()))
    _b, _ch, amp, drone = amp_harness.setup(m)
    amp_harness.run(amp, drone, 0.0, 5.0)
    assert amp.state == EXECUTING and amp.task_index == 1  # far from (8, 9) after 5 s
    assert np.hypot(*(drone.pos[:2] - [8.0, 9.0])) > 1.0


def test_move_to_point_avoids_known_obstacle(amp_harness):
    m = Mission(0, (Takeoff(1.3), MoveToPoint((5.0, 5.0, 1.3), 0), Land()))
    _b, _ch, amp, drone = amp_harness.setup(m)
    d_min = math.inf
    t = 0.0
    for _ in range(400):
        drone.apply(amp.step(drone.obs(), t))
        t += 0.1
        d_min = min(d_min, float(np.hypot(*(drone.pos[:2] - [3.0, 3.0]))))
    # The straight line from (1, 1) to (5, 5) goes through the obstacle at (3, 3).
    assert d_min > 0.2 + 0.3  # hull never touches the obstacle


def test_event_breaks_mission_reports_and_switches_on_new_mission(amp_harness):
    b, ch, amp, drone = amp_harness.setup(MISSION)
    t = amp_harness.run(amp, drone, 0.0, 30.0, until=lambda: amp.task_index >= 2)
    t = amp_harness.run(amp, drone, t, 1.0)
    drone.target = (1.0, 2.0, 0.0)
    t = amp_harness.run(amp, drone, t, 0.1)
    assert amp.state == BROKEN
    found = [m for m in ch.receive("gcs", t) if isinstance(m, ObjectFound)]
    assert len(found) == 1
    np.testing.assert_allclose(found[0].position, drone.pos + [1.0, 2.0, 0.0], atol=0.15)
    # While broken it hovers and keeps reporting (the report may have been lost).
    p0 = drone.pos.copy()
    t = amp_harness.run(amp, drone, t, 2.5)
    assert np.hypot(*(drone.pos[:2] - p0[:2])) < 0.3
    again = [m for m in ch.receive("gcs", t) if isinstance(m, ObjectFound)]
    assert len(again) >= 2
    # The new mission switches it; a stale duplicate of the old one is ignored.
    new = Mission(
        1, (Show(0.3), Inspect((3.0, 6.0, 1.3), 1.0), ReturnHome((1.0, 1.0), 1.3), Land())
    )
    ch.send(MissionAssigned("gcs", "uav_0", t, new), t)
    ch.send(MissionAssigned("gcs", "uav_0", t, MISSION), t)
    t = amp_harness.run(amp, drone, t, 0.1)
    assert amp.state == EXECUTING and amp.mission.mission_id == 1
    drone.target = None
    t = amp_harness.run(amp, drone, t, 80.0, until=lambda: amp.state == FINISHED)
    assert amp.state == FINISHED and drone.state == "landed"
    assert np.hypot(*(drone.pos[:2] - [1.0, 1.0])) < b.home_radius_m


def test_event_ignored_when_mission_does_not_monitor_it(amp_harness):
    m = Mission(0, (Takeoff(1.3), Hover(3.0), Land()))
    _b, ch, amp, drone = amp_harness.setup(m)
    drone.target = (1.0, 0.0, 0.0)
    amp_harness.run(amp, drone, 0.0, 3.0)
    assert amp.state == EXECUTING
    assert not any(isinstance(x, ObjectFound) for x in ch.receive("gcs", 10.0))


def test_without_mission_stays_landed_requests_and_heartbeats(amp_harness):
    _b, ch, amp, drone = amp_harness.setup(None)
    t = amp_harness.run(amp, drone, 0.0, 3.1)  # steps at t = 0.0 .. 3.0
    assert drone.state == "landed" and amp.state == IDLE
    msgs = ch.receive("gcs", t)
    assert sum(isinstance(x, MissionRequest) for x in msgs) == 4  # t = 0, 1, 2, 3
    hbs = [x for x in msgs if isinstance(x, Heartbeat)]
    assert len(hbs) == 7 and all(h.mission_id == -1 for h in hbs)


def test_lossy_link_mission_still_arrives_via_retries(amp_harness):
    # The GMP re-sends until a heartbeat confirms; here we play the GMP by hand.
    _b, ch, amp, drone = amp_harness.setup(None, latency=0.2, loss=0.5, seed=3)
    t, acked = 0.0, False
    for _ in range(200):
        for msg in ch.receive("gcs", t):
            if isinstance(msg, Heartbeat) and msg.mission_id == 0:
                acked = True
        if not acked and round(t * 10) % 10 == 0:
            ch.send(MissionAssigned("gcs", "uav_0", t, MISSION), t)
        drone.apply(amp.step(drone.obs(), t))
        t = round(t + 0.1, 6)
    assert acked and amp.mission is not None and amp.mission.mission_id == 0


def test_stop_silences_the_agent(amp_harness):
    _b, ch, amp, drone = amp_harness.setup(MISSION)
    amp_harness.run(amp, drone, 0.0, 1.0)
    amp.stop(1.0)
    ch.receive("gcs", 1.0)
    act = amp.step(drone.obs(), 1.1)
    assert np.all(act == 0) and ch.receive("gcs", 5.0) == []


def test_follower_ramps_down_and_separates(amp_harness):
    b = amp_harness.brief()
    lay = b.obs_layout
    pf = PathFollower(b)
    d = amp_harness.Drone(b, (1.0, 1.0))
    d.pos[2], d.state = 1.3, "flying"
    far = pf.command(d.obs(), lay, np.array([6.0, 1.0, 1.3]))
    near = pf.command(d.obs(), lay, np.array([1.1, 1.0, 1.3]))
    assert far[0] > 0.95 and 0 < near[0] < 0.3  # full speed far away, slow near the goal
    d.mates = [(0.7, 0.0, 0.0)]  # a teammate right ahead
    blocked = pf.command(d.obs(), lay, np.array([6.0, 1.0, 1.3]))
    assert blocked[0] < 0  # backs off instead of flying into it
    d.mates = [(0.7, 0.0, 1.0)]  # far below/above: ignored
    assert pf.command(d.obs(), lay, np.array([6.0, 1.0, 1.3]))[0] > 0.95


def test_turn_in_yaw_turns_the_full_angle_in_any_step_size(amp_harness):
    for angle, steps in ((2 * math.pi, 1), (-2 * math.pi, 3), (math.pi, 2)):
        m = Mission(0, (Takeoff(1.3), TurnInYaw(angle, steps), Land()))
        b, _ch, amp, drone = amp_harness.setup(m)
        t = amp_harness.run(amp, drone, 0.0, 20.0, until=lambda amp=amp: amp.task_index >= 1)
        turned = 0.0
        last = drone.yaw
        t0 = t
        while amp.task_index == 1 and t < t0 + 20.0:
            drone.apply(amp.step(drone.obs(), t))
            turned += (drone.yaw - last + math.pi) % (2 * math.pi) - math.pi
            last = drone.yaw
            t = round(t + 0.1, 6)
        assert amp.task_index == 2
        assert abs(turned - angle) < 0.25  # the whole angle, in its direction
        assert t - t0 >= abs(angle) / b.max_yaw_rate_rps - 0.3


def test_follower_lidar_safety_stops_motion_into_a_close_hit(amp_harness):
    b = amp_harness.brief()
    lay = b.obs_layout
    pf = PathFollower(b)
    d = amp_harness.Drone(b, (1.0, 1.0))
    d.pos[2], d.state = 1.3, "flying"
    goal = np.array([6.0, 1.0, 1.3])
    free = pf.command(d.obs(), lay, goal)
    o = d.obs()
    o[lay.slices["lidar"].start] = 0.42  # ray 0 looks along yaw = +x: a hit 0.12 m off the hull
    close = pf.command(o, lay, goal)
    assert free[0] > 0.95 and close[0] <= 0.0  # no more motion toward the hit
    o[lay.slices["lidar"].start + 8] = 0.42  # a hit behind instead does not stop it
    o[lay.slices["lidar"].start] = 4.0
    assert pf.command(o, lay, goal)[0] > 0.95


def test_detection_survives_a_mission_that_crossed_the_report(amp_harness):
    # The target is seen, then a newer monitoring mission (say a re-assignment sent before the
    # GMP heard of the detection) arrives: the AMP breaks it at once and keeps reporting the
    # first estimate, until a mission without the event (the GMP's answer) arrives.
    _b, ch, amp, drone = amp_harness.setup(MISSION)
    t = amp_harness.run(amp, drone, 0.0, 30.0, until=lambda: amp.task_index >= 2)
    drone.target = (1.0, 2.0, 0.0)
    t = amp_harness.run(amp, drone, t, 0.1)
    first = amp._found
    drone.target = None  # out of view from now on
    crossing = Mission(1, MISSION.tasks, frozenset({"target_detected"}))
    ch.send(MissionAssigned("gcs", "uav_0", t, crossing), t)
    ch.receive("gcs", t)
    t = amp_harness.run(amp, drone, t, 2.5)
    assert amp.state == BROKEN and amp.mission_id == 1
    found = [x for x in ch.receive("gcs", t) if isinstance(x, ObjectFound)]
    assert len(found) >= 2 and all(x.position == first for x in found)
    answer = Mission(2, (ReturnHome((1.0, 1.0), 1.3), Land()))
    ch.send(MissionAssigned("gcs", "uav_0", t, answer), t)
    t = amp_harness.run(amp, drone, t, 0.1)
    assert amp.state == EXECUTING and amp.mission_id == 2 and amp._found is None


ALT_TOL = 0.12 + 0.05  # AmpParams.alt_tol_m plus one step's overshoot


def test_show_bobs_up_and_back_and_inspect_faces_the_target(amp_harness):
    m = Mission(0, (Takeoff(1.3), Show(0.4, bobs=1), Inspect((1.0, 5.0, 1.3), 1.0), Land()))
    _b, _ch, amp, drone = amp_harness.setup(m)
    t = amp_harness.run(amp, drone, 0.0, 20.0, until=lambda: amp.task_index >= 1)
    z_max, z0 = 0.0, drone.pos[2]
    while amp.task_index == 1 and t < 30.0:
        t = amp_harness.run(amp, drone, t, 0.1)
        z_max = max(z_max, drone.pos[2])
    assert z_max >= z0 + 0.4 - ALT_TOL and abs(drone.pos[2] - z0) < ALT_TOL  # up, then back
    t = amp_harness.run(amp, drone, t, 20.0, until=lambda: amp.task_index >= 3)
    assert abs(drone.yaw - math.pi / 2) < 0.2  # (1, 1) -> (1, 5) is straight along +y
