"""The AMP's state machine on hand-built observations: task completion, event break, new mission,
the retry protocol, and the path follower's separation and ramp-down."""

import math

import numpy as np
from swarmzoo.envs.brief import CameraModel, MissionBrief
from swarmzoo.envs.observation_layout import FLIGHT_STATES, ObsLayout
from swarmzoo.planners.amp import BROKEN, EXECUTING, FINISHED, IDLE, AgentMissionPlanner
from swarmzoo.planners.comms import Channel
from swarmzoo.planners.flight_controller import PathFollower
from swarmzoo.planners.messages import (
    Heartbeat,
    MissionAssigned,
    MissionRequest,
    ObjectFound,
    TaskCompleted,
)
from swarmzoo.planners.paths import PathPlanner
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

LAYOUT = ObsLayout(16, 3)


def make_brief(**kw):
    d = dict(mission="find_target", zone_size=(9.0, 10.0), agents=("uav_0", "uav_1"),
             takeoff_points=np.array([[1.0, 1.0], [8.0, 1.0]]),
             obstacles=np.array([[3.0, 3.0, 0.2]]), cruise_altitude_m=1.3, camera=CameraModel(),
             dt=0.1, max_steps=3000, drone_radius_m=0.3, max_speed_mps=1.0, max_vz_mps=0.7,
             max_yaw_rate_rps=math.pi / 2, max_accel_mps2=2.0, home_radius_m=0.5,
             coverage_goal=0.95, n_mission_points=4, obs_layout=LAYOUT)
    d.update(kw)
    return MissionBrief(**d)


class Drone:
    """A point-mass stand-in for the env: builds observations by the layout."""

    def __init__(self, brief, xy):
        self.b = brief
        self.pos = np.array([xy[0], xy[1], 0.0])
        self.vel = np.zeros(3)
        self.yaw = 0.0
        self.state = "landed"
        self.target = None  # (dx, dy, dz) when visible
        self.mates = []

    def obs(self):
        o = np.zeros(LAYOUT.size, dtype=np.float32)
        o[LAYOUT.slices["pos"]] = self.pos
        o[LAYOUT.slices["yaw"]] = self.yaw
        o[LAYOUT.slices["vel"]] = self.vel
        o[LAYOUT.slices["flight_state"]] = np.eye(4)[FLIGHT_STATES.index(self.state)]
        o[LAYOUT.slices["lidar"]] = 4.0
        tm = np.zeros((3, 4))
        for i, m in enumerate(self.mates[:3]):
            tm[i] = [*m, 1.0]
        o[LAYOUT.slices["teammates"]] = tm.ravel()
        if self.target is not None:
            o[LAYOUT.slices["target"]] = [1.0, *self.target]
        return o

    def apply(self, act):
        b, dt = self.b, self.b.dt
        if self.state == "landed":
            if act[2] > 0:
                self.state = "flying"
            else:
                return
        cmd = np.array([act[0] * b.max_speed_mps, act[1] * b.max_speed_mps, act[2] * b.max_vz_mps])
        dv = np.clip(cmd - self.vel, -b.max_accel_mps2 * dt, b.max_accel_mps2 * dt)
        self.vel = self.vel + dv
        self.pos = self.pos + self.vel * dt
        self.yaw = (self.yaw + act[3] * b.max_yaw_rate_rps * dt + math.pi) % (2 * math.pi) - math.pi
        if self.pos[2] <= 0.0:
            self.pos[2], self.vel[:] = 0.0, 0.0
            self.state = "landed"


def setup(mission=None, latency=0.0, loss=0.0, seed=0):
    b = make_brief()
    ch = Channel(latency, loss, np.random.default_rng(seed))
    planner = PathPlanner(b.obstacles, b.zone_size, b.drone_radius_m + 0.2)
    amp = AgentMissionPlanner("uav_0", b, ch, planner)
    drone = Drone(b, (1.0, 1.0))
    if mission is not None:
        ch.send(MissionAssigned("gmp", "uav_0", 0.0, mission), 0.0)
    return b, ch, amp, drone


def run(amp, drone, t0, seconds, dt=0.1, until=None):
    t = t0
    for _ in range(int(round(seconds / dt))):
        drone.apply(amp.step(drone.obs(), t))
        t = round(t + dt, 6)
        if until is not None and until():
            break
    return t


MISSION = Mission(0, (Takeoff(1.3), Hover(0.5), MoveToPoint((5.0, 5.0, 1.3), 0),
                      TurnInYaw(2 * math.pi, 4), Land()), frozenset({"target_detected"}))


def test_runs_tasks_in_order_reports_completion_and_lands():
    b, ch, amp, drone = setup(MISSION)
    assert amp.state == IDLE
    completed = []
    t = 0.0
    for _ in range(600):
        drone.apply(amp.step(drone.obs(), t))
        t = round(t + 0.1, 6)
        for msg in ch.receive("gmp", t):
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


def test_task_not_completed_before_goal_reached():
    m = Mission(0, (Takeoff(1.3), MoveToPoint((8.0, 9.0, 1.3), 0), Land()))
    b, ch, amp, drone = setup(m)
    run(amp, drone, 0.0, 5.0)
    assert amp.state == EXECUTING and amp.task_index == 1  # far from (8, 9) after 5 s
    assert np.hypot(*(drone.pos[:2] - [8.0, 9.0])) > 1.0


def test_move_to_point_avoids_known_obstacle():
    m = Mission(0, (Takeoff(1.3), MoveToPoint((5.0, 5.0, 1.3), 0), Land()))
    b, ch, amp, drone = setup(m)
    d_min = math.inf
    t = 0.0
    for _ in range(400):
        drone.apply(amp.step(drone.obs(), t))
        t += 0.1
        d_min = min(d_min, float(np.hypot(*(drone.pos[:2] - [3.0, 3.0]))))
    # The straight line from (1, 1) to (5, 5) goes through the obstacle at (3, 3).
    assert d_min > 0.2 + 0.3  # hull never touches the obstacle


def test_event_breaks_mission_reports_and_switches_on_new_mission():
    b, ch, amp, drone = setup(MISSION)
    t = run(amp, drone, 0.0, 30.0, until=lambda: amp.task_index >= 2)
    t = run(amp, drone, t, 1.0)
    drone.target = (1.0, 2.0, 0.0)
    t = run(amp, drone, t, 0.1)
    assert amp.state == BROKEN
    found = [m for m in ch.receive("gmp", t) if isinstance(m, ObjectFound)]
    assert len(found) == 1
    np.testing.assert_allclose(found[0].position, drone.pos + [1.0, 2.0, 0.0], atol=0.15)
    # While broken it hovers and keeps reporting (the report may have been lost).
    p0 = drone.pos.copy()
    t = run(amp, drone, t, 2.5)
    assert np.hypot(*(drone.pos[:2] - p0[:2])) < 0.3
    again = [m for m in ch.receive("gmp", t) if isinstance(m, ObjectFound)]
    assert len(again) >= 2
    # The new mission switches it; a stale duplicate of the old one is ignored.
    new = Mission(1, (Show(0.3), Inspect((3.0, 6.0, 1.3), 1.0), ReturnHome((1.0, 1.0), 1.3),
                      Land()))
    ch.send(MissionAssigned("gmp", "uav_0", t, new), t)
    ch.send(MissionAssigned("gmp", "uav_0", t, MISSION), t)
    t = run(amp, drone, t, 0.1)
    assert amp.state == EXECUTING and amp.mission.mission_id == 1
    drone.target = None
    t = run(amp, drone, t, 80.0, until=lambda: amp.state == FINISHED)
    assert amp.state == FINISHED and drone.state == "landed"
    assert np.hypot(*(drone.pos[:2] - [1.0, 1.0])) < b.home_radius_m


def test_event_ignored_when_mission_does_not_monitor_it():
    m = Mission(0, (Takeoff(1.3), Hover(3.0), Land()))
    b, ch, amp, drone = setup(m)
    drone.target = (1.0, 0.0, 0.0)
    run(amp, drone, 0.0, 3.0)
    assert amp.state == EXECUTING
    assert not any(isinstance(x, ObjectFound) for x in ch.receive("gmp", 10.0))


def test_without_mission_stays_landed_requests_and_heartbeats():
    b, ch, amp, drone = setup(None)
    t = run(amp, drone, 0.0, 3.1)  # steps at t = 0.0 .. 3.0
    assert drone.state == "landed" and amp.state == IDLE
    msgs = ch.receive("gmp", t)
    assert sum(isinstance(x, MissionRequest) for x in msgs) == 4  # t = 0, 1, 2, 3
    hbs = [x for x in msgs if isinstance(x, Heartbeat)]
    assert len(hbs) == 7 and all(h.mission_id == -1 for h in hbs)


def test_lossy_link_mission_still_arrives_via_retries():
    # The GMP re-sends until a heartbeat confirms; here we play the GMP by hand.
    b, ch, amp, drone = setup(None, latency=0.2, loss=0.5, seed=3)
    t, acked = 0.0, False
    for _ in range(200):
        for msg in ch.receive("gmp", t):
            if isinstance(msg, Heartbeat) and msg.mission_id == 0:
                acked = True
        if not acked and round(t * 10) % 10 == 0:
            ch.send(MissionAssigned("gmp", "uav_0", t, MISSION), t)
        drone.apply(amp.step(drone.obs(), t))
        t = round(t + 0.1, 6)
    assert acked and amp.mission is not None and amp.mission.mission_id == 0


def test_stop_silences_the_agent():
    b, ch, amp, drone = setup(MISSION)
    run(amp, drone, 0.0, 1.0)
    amp.stop(1.0)
    ch.receive("gmp", 1.0)
    act = amp.step(drone.obs(), 1.1)
    assert np.all(act == 0) and ch.receive("gmp", 5.0) == []


def test_follower_ramps_down_and_separates():
    b = make_brief()
    pf = PathFollower(b)
    d = Drone(b, (1.0, 1.0))
    d.pos[2], d.state = 1.3, "flying"
    far = pf.command(d.obs(), LAYOUT, np.array([6.0, 1.0, 1.3]))
    near = pf.command(d.obs(), LAYOUT, np.array([1.1, 1.0, 1.3]))
    assert far[0] > 0.95 and 0 < near[0] < 0.3  # full speed far away, slow near the goal
    d.mates = [(0.7, 0.0, 0.0)]  # a teammate right ahead
    blocked = pf.command(d.obs(), LAYOUT, np.array([6.0, 1.0, 1.3]))
    assert blocked[0] < 0  # backs off instead of flying into it
    d.mates = [(0.7, 0.0, 1.0)]  # far below/above: ignored
    assert pf.command(d.obs(), LAYOUT, np.array([6.0, 1.0, 1.3]))[0] > 0.95


def test_turn_in_yaw_turns_the_full_angle_in_any_step_size():
    for angle, steps in ((2 * math.pi, 1), (-2 * math.pi, 3), (math.pi, 2)):
        m = Mission(0, (Takeoff(1.3), TurnInYaw(angle, steps), Land()))
        b, ch, amp, drone = setup(m)
        t = run(amp, drone, 0.0, 20.0, until=lambda: amp.task_index >= 1)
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


def test_follower_lidar_safety_stops_motion_into_a_close_hit():
    b = make_brief()
    pf = PathFollower(b)
    d = Drone(b, (1.0, 1.0))
    d.pos[2], d.state = 1.3, "flying"
    goal = np.array([6.0, 1.0, 1.3])
    free = pf.command(d.obs(), LAYOUT, goal)
    o = d.obs()
    o[LAYOUT.slices["lidar"].start] = 0.42  # ray 0 looks along yaw = +x: a hit 0.12 m off the hull
    close = pf.command(o, LAYOUT, goal)
    assert free[0] > 0.95 and close[0] <= 0.0  # no more motion toward the hit
    o[LAYOUT.slices["lidar"].start + 8] = 0.42  # a hit behind instead does not stop it
    o[LAYOUT.slices["lidar"].start] = 4.0
    assert pf.command(o, LAYOUT, goal)[0] > 0.95


def test_detection_survives_a_mission_that_crossed_the_report():
    # The target is seen, then a newer monitoring mission (say a re-assignment sent before the
    # GMP heard of the detection) arrives: the AMP breaks it at once and keeps reporting the
    # first estimate, until a mission without the event (the GMP's answer) arrives.
    b, ch, amp, drone = setup(MISSION)
    t = run(amp, drone, 0.0, 30.0, until=lambda: amp.task_index >= 2)
    drone.target = (1.0, 2.0, 0.0)
    t = run(amp, drone, t, 0.1)
    first = amp._found
    drone.target = None  # out of view from now on
    crossing = Mission(1, MISSION.tasks, frozenset({"target_detected"}))
    ch.send(MissionAssigned("gmp", "uav_0", t, crossing), t)
    ch.receive("gmp", t)
    t = run(amp, drone, t, 2.5)
    assert amp.state == BROKEN and amp.mission_id == 1
    found = [x for x in ch.receive("gmp", t) if isinstance(x, ObjectFound)]
    assert len(found) >= 2 and all(x.position == first for x in found)
    answer = Mission(2, (ReturnHome((1.0, 1.0), 1.3), Land()))
    ch.send(MissionAssigned("gmp", "uav_0", t, answer), t)
    t = run(amp, drone, t, 0.1)
    assert amp.state == EXECUTING and amp.mission_id == 2 and amp._found is None


ALT_TOL = 0.12 + 0.05  # AmpParams.alt_tol_m plus one step's overshoot


def test_show_bobs_up_and_back_and_inspect_faces_the_target():
    m = Mission(0, (Takeoff(1.3), Show(0.4, bobs=1), Inspect((1.0, 5.0, 1.3), 1.0), Land()))
    b, ch, amp, drone = setup(m)
    t = run(amp, drone, 0.0, 20.0, until=lambda: amp.task_index >= 1)
    z_max, z0 = 0.0, drone.pos[2]
    while amp.task_index == 1 and t < 30.0:
        t = run(amp, drone, t, 0.1)
        z_max = max(z_max, drone.pos[2])
    assert z_max >= z0 + 0.4 - ALT_TOL and abs(drone.pos[2] - z0) < ALT_TOL  # up, then back
    t = run(amp, drone, t, 20.0, until=lambda: amp.task_index >= 3)
    assert abs(drone.yaw - math.pi / 2) < 0.2  # (1, 1) -> (1, 5) is straight along +y
