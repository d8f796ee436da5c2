"""The pymunk world: walls, obstacle cylinders and drones, with flight states.

Horizontal motion is simulated by pymunk: drones are dynamic circles (infinite moment, no
rotation) whose velocity is set each step by a tracker that follows the commanded velocity
under an acceleration limit and a speed limit; pymunk integrates, resolves contacts and reports
them through collision callbacks. Altitude and yaw are kinematic (commanded rate, clipped to the
rate limits), so they live in numpy arrays.

Flight states (2.5D): ``landed`` -> (vz command > 0) -> ``flying`` -> (descends to z = 0 while
nearly still) -> ``landed``. A drone that touches z = 0 while still moving faster than
``land_speed`` stays ``flying`` at z = 0 until it slows down. ``crashed`` and ``failed`` are
final. Landed, crashed and failed drones get a shape filter that takes them out of all
collisions and have zero velocity. In 2D mode every drone starts ``flying`` at the cruise
altitude and stays there (no take-off or landing).

Collisions: drone-obstacle and drone-wall contacts are counted when they begin (pymunk
``begin``). Drone-drone contacts count when two hulls start to overlap in xy (pymunk ``begin``)
while their altitudes differ by less than ``drone_overlap_dz``; pairs that overlap in xy at
different altitudes are ignored by pymunk until they separate, and count as a contact if one
drone climbs or descends into the other meanwhile (checked in numpy each step, no per-substep
callbacks). A resolved contact keeps being resolved until the hulls separate in xy. In
``collision_mode="crash"`` every counted contact crashes the drones involved.

Hot path: one batched read (`pymunk.batch`) of all positions and velocities and one batched
write of all velocities per step; callbacks only run on contact.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pymunk.batch as pb
from swarmzoo.envs.config import EnvConfig

LANDED, FLYING, CRASHED, FAILED = 0, 1, 2, 3
STATE_NAMES = ("landed", "flying", "crashed", "failed")

CT_DRONE, CT_OBSTACLE, CT_WALL = 1, 2, 3
_ACTIVE_FILTER = pymunk.ShapeFilter(categories=0b1, mask=pymunk.ShapeFilter.ALL_MASKS())
_INACTIVE_FILTER = pymunk.ShapeFilter(categories=0, mask=0)
_FIELDS = pb.BodyFields.BODY_ID | pb.BodyFields.POSITION | pb.BodyFields.VELOCITY
_POS_VEL = pb.BodyFields.POSITION | pb.BodyFields.VELOCITY
_VEL = pb.BodyFields.VELOCITY
_TWO_PI = 2.0 * math.pi


class World:
    """One episode's physical world. Build a new one at every reset (obstacles change)."""

    def __init__(self, zone: tuple[float, float], obstacles: np.ndarray, takeoff: np.ndarray,
                 cfg: EnvConfig, cruise_altitude: float) -> None:
        self.cfg = cfg
        self.zone = (float(zone[0]), float(zone[1]))
        self.obstacles = np.asarray(obstacles, dtype=np.float64).reshape(-1, 3)
        self.n = n = len(takeoff)
        self.mode_2d = cfg.mode == "2d"
        self.cruise_altitude = float(cruise_altitude)
        self.space = space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.damping = 1.0
        space.collision_slop = 0.005  # metres (pymunk's default 0.1 assumes pixel units)
        space.collision_bias = 1e-6   # push overlapping shapes apart within a few substeps
        self._sub_dt = cfg.dt / cfg.substeps
        self._substeps = range(cfg.substeps)
        W, H = self.zone
        sb = space.static_body
        # Walls as thin segments on the boundary (their inner face is the zone edge).
        wall_r = 0.05
        corners = [(-wall_r, -wall_r), (W + wall_r, -wall_r), (W + wall_r, H + wall_r),
                   (-wall_r, H + wall_r)]
        for a, b in zip(corners, corners[1:] + corners[:1]):
            seg = pymunk.Segment(sb, a, b, wall_r)
            seg.collision_type = CT_WALL
            seg.elasticity, seg.friction = 0.0, 0.0
            space.add(seg)
        for x, y, r in self.obstacles:
            c = pymunk.Circle(sb, float(r), (float(x), float(y)))
            c.collision_type = CT_OBSTACLE
            c.elasticity, c.friction = 0.0, 0.0
            space.add(c)
        self.bodies: list[pymunk.Body] = []
        self.shapes: list[pymunk.Circle] = []
        for i, (x, y) in enumerate(np.asarray(takeoff, dtype=np.float64)):
            body = pymunk.Body(1.0, math.inf)
            body.position = (float(x), float(y))
            shape = pymunk.Circle(body, cfg.drone_radius)
            shape.collision_type = CT_DRONE
            shape.elasticity, shape.friction = 0.0, 0.0
            shape.drone_index = i
            space.add(body, shape)
            self.bodies.append(body)
            self.shapes.append(shape)
        # Body order of pymunk's batch API -> drone index (static body included, mapped to -1).
        self._buf = pb.Buffer()
        pb.get_space_bodies(space, _FIELDS, self._buf)
        ids = np.frombuffer(self._buf.int_buf(), dtype=np.uintp)
        id_to_drone = {b.id: i for i, b in enumerate(self.bodies)}
        order = np.array([id_to_drone.get(int(k), -1) for k in ids])
        self._nb = len(order)
        drone_rows = np.flatnonzero(order >= 0)
        rows = drone_rows[np.argsort(order[drone_rows])]  # batch row of drone i
        # pymunk lists bodies in insertion order: then a slice avoids a gather per step.
        self._rows = slice(0, n) if np.array_equal(rows, np.arange(n)) else rows
        self._vbuf = np.zeros(2 * self._nb)
        self._vbuf_view = self._vbuf.reshape(-1, 2)
        self._setbuf = pb.Buffer()
        self._setbuf.set_float_buf(self._vbuf)
        # State arrays (the env reads these directly).
        self.pos = np.asarray(takeoff, dtype=np.float64).copy()
        self.vel = np.zeros((n, 2))
        self.z = np.zeros(n)
        self.vz = np.zeros(n)
        self.yaw = np.full(n, math.pi / 2)  # facing +y, into the zone from the bottom side
        self.yaw_rate = np.zeros(n)
        self.state = np.full(n, LANDED, dtype=np.int8)
        self.collisions = np.zeros(n, dtype=np.int64)
        self.path_length = np.zeros(n)
        self.total_collisions = 0
        if self.mode_2d:
            self.state[:] = FLYING
            self.z[:] = self.cruise_altitude
        else:
            for s in self.shapes:
                s.filter = _INACTIVE_FILTER
        # Cached masks, updated only on state transitions (rare) instead of every step.
        self.flying = self.state == FLYING
        self._fly_f = self.flying[:, None].astype(np.float64)
        self.n_landed = int((self.state == LANDED).sum())
        self._rate_scale = np.array([cfg.max_speed, cfg.max_speed,
                                     0.0 if self.mode_2d else cfg.max_vz, cfg.max_yaw_rate])
        self.no_events = self._no = np.zeros(n, dtype=bool)
        self._no.setflags(write=False)
        self.no_collisions = self._zero_int = np.zeros(n, dtype=np.int64)
        self._zero_int.setflags(write=False)
        self._dv_lim = cfg.max_accel * cfg.dt
        self._hits: list[int] = []
        self._dd_new: list[tuple[int, int]] = []       # drone pairs that started touching
        self._dd_ignored: set[tuple[int, int]] = set()  # overlapping in xy, apart in z
        space.on_collision(CT_DRONE, CT_OBSTACLE, begin=self._on_static_hit)
        space.on_collision(CT_DRONE, CT_WALL, begin=self._on_static_hit)
        space.on_collision(CT_DRONE, CT_DRONE, begin=self._on_drone_begin,
                           separate=self._on_drone_separate)

    # ---- collision callbacks ----------------------------------------------------------------

    def _on_static_hit(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        a, b = arbiter.shapes
        self._hits.append(a.drone_index if a.collision_type == CT_DRONE else b.drone_index)

    def _on_drone_begin(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        # Two hulls start to overlap in xy. At overlapping altitudes it is a contact (counted,
        # resolved by pymunk); otherwise pymunk ignores the pair until it separates, and
        # `step` watches it in case one drone climbs or descends into the other.
        a, b = arbiter.shapes
        i, j = a.drone_index, b.drone_index
        key = (i, j) if i < j else (j, i)
        if abs(self.z[i] - self.z[j]) < self.cfg.drone_overlap_dz:
            self._dd_new.append(key)
        else:
            arbiter.process_collision = False
            self._dd_ignored.add(key)

    def _on_drone_separate(self, arbiter: pymunk.Arbiter, space: pymunk.Space,
                           data: object) -> None:
        a, b = arbiter.shapes
        i, j = a.drone_index, b.drone_index
        self._dd_ignored.discard((i, j) if i < j else (j, i))

    def _vertical_contacts(self) -> None:
        """Pairs overlapping in xy (ignored by pymunk) whose altitudes now overlap: contacts.

        Counted once; the pair stays ignored by pymunk (no horizontal push) until it separates.
        """
        pairs = np.array(sorted(self._dd_ignored))
        i, j = pairs[:, 0], pairs[:, 1]
        hit = (np.abs(self.z[i] - self.z[j]) < self.cfg.drone_overlap_dz) & self.flying[i]
        hit &= self.flying[j]
        for k in np.flatnonzero(hit).tolist():
            key = (int(i[k]), int(j[k]))
            self._dd_ignored.discard(key)
            self._dd_new.append(key)

    # ---- state changes ----------------------------------------------------------------------

    @property
    def active(self) -> np.ndarray:
        """(N,) bool: flying drones."""
        return self.state == FLYING

    def _take_off(self, i: int) -> None:
        self.state[i] = FLYING
        self.flying[i] = True
        self._fly_f[i] = 1.0
        self.n_landed -= 1
        self.shapes[i].filter = _ACTIVE_FILTER

    def _deactivate(self, i: int, state: int) -> None:
        if self.state[i] == LANDED:
            self.n_landed -= 1
        self.state[i] = state
        self.flying[i] = False
        self._fly_f[i] = 0.0
        if state == LANDED:
            self.n_landed += 1
        self.vel[i] = 0.0
        self.vz[i] = 0.0
        self.yaw_rate[i] = 0.0
        self.shapes[i].filter = _INACTIVE_FILTER
        if state in (CRASHED, FAILED):
            self.z[i] = 0.0

    def fail(self, i: int) -> bool:
        """Drone ``i`` fails (fault injection). Returns False if it was already out."""
        if self.state[i] in (CRASHED, FAILED):
            return False
        self._deactivate(i, FAILED)
        return True

    # ---- step -------------------------------------------------------------------------------

    def step(self, cmd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Advance one ``dt`` under normalised commands ``cmd`` (N, 4) = vx, vy, vz, yaw rate.

        ``cmd`` must already be finite and clipped to [-1, 1]; rows of out drones are ignored.
        Returns per-drone event arrays ``(took_off, landed, collisions, crashed)``: bool, bool,
        int (counted contacts this step), bool. An array without events is the shared
        read-only ``self.no_events`` / ``self.no_collisions`` (test with ``is``).
        """
        cfg = self.cfg
        dt = cfg.dt
        took_off = self._no
        if self.n_landed:
            to = self.state == LANDED
            to &= cmd[:, 2] > 0.0
            if np.count_nonzero(to):
                took_off = to
                for i in np.flatnonzero(to).tolist():
                    self._take_off(i)
        flying = self.flying
        # Commanded rates (m/s, rad/s); zero for drones that are not flying.
        rates = cmd * self._rate_scale
        rates *= self._fly_f
        # Horizontal tracker: target speed clipped to max_speed, change to max_accel * dt.
        ms = cfg.max_speed
        v = rates[:, :2]
        sp = np.hypot(v[:, 0], v[:, 1])
        np.maximum(sp, ms, out=sp)
        np.divide(ms, sp, out=sp)
        v *= sp[:, None]
        vel0 = self.vel
        v -= vel0
        dn = np.hypot(v[:, 0], v[:, 1])
        lim = self._dv_lim
        np.maximum(dn, lim, out=dn)
        np.divide(lim, dn, out=dn)
        v *= dn[:, None]
        v += vel0  # non-flying rows: rates and vel are both 0
        self._vbuf_view[self._rows] = v
        space = self.space
        pb.set_space_bodies(space, _VEL, self._setbuf)
        hits = self._hits
        hits.clear()
        dd = self._dd_new
        dd.clear()
        sub_dt = self._sub_dt
        for _ in self._substeps:
            space.step(sub_dt)
        buf = self._buf
        buf.clear()
        pb.get_space_bodies(space, _POS_VEL, buf)
        # A copy: the batch buffer's memory is reused by the next read.
        pv = np.array(np.frombuffer(buf.float_buf(), dtype=np.float64).reshape(-1, 4)[self._rows])
        old_pos = self.pos
        self.pos = pos = pv[:, :2]
        self.vel = vel = pv[:, 2:4]  # non-flying drones have no contacts: they stay at 0
        # Altitude and yaw: kinematic, rate-limited.
        d = pos - old_pos
        step_len = np.hypot(d[:, 0], d[:, 1])
        if not self.mode_2d:
            old_z = self.z
            z = rates[:, 2] * dt
            z += old_z
            np.minimum(z, cfg.max_altitude, out=z)
            np.maximum(z, 0.0, out=z)
            dz = z - old_z
            self.z = z
            self.vz = dz * (1.0 / dt)
            step_len = np.hypot(step_len, dz)
        self.path_length += step_len
        yr = rates[:, 3]
        self.yaw_rate = yr
        yaw = yr * dt
        yaw += self.yaw
        yaw += math.pi
        np.remainder(yaw, _TWO_PI, out=yaw)
        yaw -= math.pi
        self.yaw = yaw
        # Collisions.
        if self._dd_ignored:
            self._vertical_contacts()
        coll = self._zero_int
        crashed = self._no
        if hits or dd:
            coll = np.zeros(self.n, dtype=np.int64)
            if hits:
                np.add.at(coll, hits, 1)
            for i, j in dd:
                coll[i] += 1
                coll[j] += 1
            coll[~flying] = 0
            self.collisions += coll
            self.total_collisions += int(coll.sum())
            if cfg.collision_mode == "crash" and np.count_nonzero(coll):
                crashed = coll > 0
                for i in np.flatnonzero(crashed).tolist():
                    self._deactivate(i, CRASHED)
        # Landing: at the ground and nearly still.
        landed = self._no
        if not self.mode_2d:
            low = self.z <= 0.0
            low &= flying
            if np.count_nonzero(low):
                low &= np.hypot(vel[:, 0], vel[:, 1]) <= cfg.land_speed
                if np.count_nonzero(low):
                    landed = low
                    for i in np.flatnonzero(low).tolist():
                        self._deactivate(i, LANDED)
        return took_off, landed, coll, crashed

    def bare_step(self) -> None:
        """Only the pymunk substeps of one env step (for the benchmark's bare-physics rate)."""
        for _ in self._substeps:
            self.space.step(self._sub_dt)
