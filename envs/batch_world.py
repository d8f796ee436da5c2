"""The physics of ``B`` independent worlds: one pymunk space per world, numpy state over all.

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
callbacks). A resolved contact keeps being resolved until the hulls separate in xy. Landed
drones are out of pymunk, so a flying drone whose hull overlaps a landed drone's in xy below
``drone_overlap_dz`` (descending onto it, or hovering inside its hull) is a contact of both,
checked in numpy each step and counted when it begins. In ``collision_mode="crash"`` every
counted contact crashes the drones involved.

Batching. Every world has its own ``pymunk.Space`` (worlds never share a contact, a spatial hash
or a floating-point offset, so world ``b`` computes bit for bit what a one-world batch computes
from the same start). All state (poses, velocities, flight states, counters) lives in ``(B, n)``
arrays and the tracker, altitude, yaw and landing rules run as numpy over every drone of every
world at once. Per world and step only the C calls remain: write the velocities (one batched
body write straight from a row of the ``(B, bodies, 2)`` array), ``substeps`` x ``cpSpaceStep``
and one batched read into a row of the ``(B, bodies, 4)`` array, called through pymunk's cffi
``lib`` (what ``Space.step`` calls after its Python bookkeeping for adding and removing
objects during a step, which this module never does). Callbacks only run on contact. A world's
space and the C views onto its bodies are built by `swarmzoo.envs.world_space`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pymunk
from pymunk._chipmunk import lib
from swarmzoo.envs.config import EnvConfig
from swarmzoo.envs.world_space import (
    ACTIVE_FILTER,
    CT_DRONE,
    CT_OBSTACLE,
    CT_WALL,
    GET_FN,
    INACTIVE_FILTER,
    READ_SLACK,
    SET_FN,
    Slot,
    body_order,
    build_space,
)

LANDED, FLYING, CRASHED, FAILED = 0, 1, 2, 3
STATE_NAMES = ("landed", "flying", "crashed", "failed")
_TWO_PI = 2.0 * math.pi


class WorldEvents(NamedTuple):
    """What happened to the drones in one `BatchWorld.step`: ``(B, n)`` arrays, each None when
    no drone of any world had that event this step."""

    took_off: np.ndarray | None  # bool: left the ground
    landed: np.ndarray | None  # bool: touched down nearly still
    collisions: np.ndarray | None  # int: contacts counted this step
    crashed: np.ndarray | None  # bool: crashed by a contact (collision_mode "crash")


class BatchWorld:
    """``B`` worlds of ``n`` drones. Build world ``b`` with `build` at each of its resets."""

    def __init__(self, n_worlds: int, n: int, cfg: EnvConfig, cruise_altitude: float) -> None:
        self.B, self.n, self.cfg = B, n, _ = int(n_worlds), int(n), cfg
        self.mode_2d = cfg.mode == "2d"
        self.cruise_altitude = float(cruise_altitude)
        self._sub_dt = cfg.dt / cfg.substeps
        self._n_sub = cfg.substeps
        self.pos = np.zeros((B, n, 2))
        self.vel = np.zeros((B, n, 2))
        self.z = np.zeros((B, n))
        self.vz = np.zeros((B, n))
        self.yaw = np.full((B, n), math.pi / 2)  # facing +y, into the zone from the bottom side
        self.yaw_rate = np.zeros((B, n))
        self.state = np.full((B, n), LANDED, dtype=np.int8)
        self.collisions = np.zeros((B, n), dtype=np.int64)
        self.path_length = np.zeros((B, n))
        self.total_collisions = np.zeros(B, dtype=np.int64)
        self.flying = np.zeros((B, n), dtype=bool)
        self._fly_f = np.zeros((B, n, 1))
        self.n_landed = np.zeros(B, dtype=np.int64)
        self._rate_scale = np.array(
            [cfg.max_speed, cfg.max_speed, 0.0 if self.mode_2d else cfg.max_vz, cfg.max_yaw_rate]
        )
        self._dv_lim = cfg.max_accel * cfg.dt
        self._slots: list[Slot | None] = [None] * B
        self._nb: int | None = None  # bodies per space (drones, plus pymunk's static body)
        self._rows: slice | np.ndarray = slice(0, n)
        self._vset: np.ndarray | None = None
        self._vget: np.ndarray | None = None
        self._int_arr = lib.pmIntArrayNew(4)
        self._c_slots: list[tuple | None] = [None] * B  # the cffi handles `_physics` uses
        self._hits: list[tuple[int, int]] = []  # (world, drone) static contacts
        self._dd_new: list[tuple[int, int, int]] = []  # (world, i, j) drone pairs touching
        self._ground: list[set[tuple[int, int]]] = [set() for _ in range(B)]  # (flying, landed)
        self.built = np.zeros(B, dtype=bool)

    def __del__(self) -> None:
        arr, self._int_arr = getattr(self, "_int_arr", None), None
        if arr is not None:
            lib.pmIntArrayFree(arr)

    # ---- building a world -------------------------------------------------------------------

    def build(
        self, b: int, zone: tuple[float, float], obstacles: np.ndarray, takeoff: np.ndarray
    ) -> None:
        """(Re)build world ``b``: a fresh space with walls, obstacles and the drones landed on
        their takeoff points (flying at the cruise altitude in 2D mode)."""
        takeoff = np.asarray(takeoff, dtype=np.float64).reshape(self.n, 2)
        space, bodies, shapes = build_space(zone, obstacles, takeoff, self.cfg.drone_radius)
        self._layout_buffers(b, space, bodies)
        slot = Slot(space, shapes, self._vset[b].reshape(-1), self._vget[b], self._int_arr)
        self._slots[b] = slot
        self._c_slots[b] = slot.c_handles
        space.on_collision(CT_DRONE, CT_OBSTACLE, begin=self._on_static_hit, data=b)
        space.on_collision(CT_DRONE, CT_WALL, begin=self._on_static_hit, data=b)
        space.on_collision(
            CT_DRONE, CT_DRONE, begin=self._on_drone_begin, separate=self._on_drone_separate, data=b
        )
        self.pos[b] = takeoff
        self.vel[b] = 0.0
        self.vz[b] = 0.0
        self.yaw[b] = math.pi / 2
        self.yaw_rate[b] = 0.0
        self.collisions[b] = 0
        self.path_length[b] = 0.0
        self.total_collisions[b] = 0
        self._ground[b] = set()
        self._vset[b] = 0.0
        if self.mode_2d:
            self.state[b] = FLYING
            self.z[b] = self.cruise_altitude
        else:
            self.state[b] = LANDED
            self.z[b] = 0.0
            for s in shapes:
                s.filter = INACTIVE_FILTER
        self.flying[b] = self.state[b] == FLYING
        self._fly_f[b, :, 0] = self.flying[b]
        self.n_landed[b] = int(np.count_nonzero(self.state[b] == LANDED))
        self.built[b] = True

    def _layout_buffers(self, b: int, space: pymunk.Space, bodies: list[pymunk.Body]) -> None:
        """Order of the batch API's bodies -> drone rows (the same in every world)."""
        order = body_order(space, bodies)
        drone_rows = np.flatnonzero(order >= 0)
        rows = drone_rows[np.argsort(order[drone_rows])]
        # pymunk lists bodies in insertion order: then a slice avoids a gather per step.
        rows = slice(0, self.n) if np.array_equal(rows, np.arange(self.n)) else rows
        if self._nb is None:
            self._nb, self._rows = len(order), rows
            self._vset = np.zeros((self.B, self._nb, 2))
            self._vget = np.zeros((self.B, 4 * self._nb + READ_SLACK))
        elif len(order) != self._nb or not _same_rows(rows, self._rows):
            raise RuntimeError(
                "BatchWorld: pymunk listed the bodies of two worlds in different "
                "orders; the batch cannot share one row map"
            )

    # ---- collision callbacks ----------------------------------------------------------------

    def _on_static_hit(self, arbiter: pymunk.Arbiter, space: pymunk.Space, b: int) -> None:
        s1, s2 = arbiter.shapes
        self._hits.append((b, s1.drone_index if s1.collision_type == CT_DRONE else s2.drone_index))

    def _on_drone_begin(self, arbiter: pymunk.Arbiter, space: pymunk.Space, b: int) -> None:
        # Two hulls start to overlap in xy. At overlapping altitudes it is a contact (counted,
        # resolved by pymunk); otherwise pymunk ignores the pair until it separates, and
        # `step` watches it in case one drone climbs or descends into the other.
        s1, s2 = arbiter.shapes
        i, j = s1.drone_index, s2.drone_index
        key = (i, j) if i < j else (j, i)
        if abs(self.z[b, i] - self.z[b, j]) < self.cfg.drone_overlap_dz:
            self._dd_new.append((b, *key))
        else:
            arbiter.process_collision = False
            self._slots[b].ignored.add(key)

    def _on_drone_separate(self, arbiter: pymunk.Arbiter, space: pymunk.Space, b: int) -> None:
        s1, s2 = arbiter.shapes
        i, j = s1.drone_index, s2.drone_index
        self._slots[b].ignored.discard((i, j) if i < j else (j, i))

    def _vertical_contacts(self, b: int, ignored: set[tuple[int, int]]) -> None:
        """Pairs overlapping in xy (ignored by pymunk) whose altitudes now overlap: contacts.

        Counted once; the pair stays ignored by pymunk (no horizontal push) until it separates.
        """
        pairs = np.array(sorted(ignored))
        i, j = pairs[:, 0], pairs[:, 1]
        z, fl = self.z[b], self.flying[b]
        hit = (np.abs(z[i] - z[j]) < self.cfg.drone_overlap_dz) & fl[i]
        hit &= fl[j]
        for k in np.flatnonzero(hit).tolist():
            key = (int(i[k]), int(j[k]))
            ignored.discard(key)
            self._dd_new.append((b, *key))

    def _ground_contacts(self) -> None:
        """Flying drones inside a landed drone's hull (xy overlap, below ``drone_overlap_dz``):
        a contact of both, appended to ``_dd_new`` when the pair starts to touch."""
        low = self.z < self.cfg.drone_overlap_dz
        low &= self.flying
        low &= (self.n_landed > 0)[:, None]
        worlds = set(np.flatnonzero(low.any(axis=1)).tolist())
        worlds.update(b for b, pairs in enumerate(self._ground) if pairs)
        reach = 2.0 * self.cfg.drone_radius
        for b in sorted(worlds):
            fi, lj = np.flatnonzero(low[b]), np.flatnonzero(self.state[b] == LANDED)
            now: set[tuple[int, int]] = set()
            if len(fi) and len(lj):
                pos = self.pos[b]
                d = pos[fi][:, None, :] - pos[lj][None, :, :]
                near = np.hypot(d[..., 0], d[..., 1]) < reach
                now = {(int(fi[a]), int(lj[c])) for a, c in zip(*np.nonzero(near))}
            for i, j in sorted(now - self._ground[b]):
                self._dd_new.append((b, i, j))
            self._ground[b] = now

    # ---- state changes ----------------------------------------------------------------------

    def _take_off(self, b: int, i: int) -> None:
        self.state[b, i] = FLYING
        self.flying[b, i] = True
        self._fly_f[b, i] = 1.0
        self.n_landed[b] -= 1
        self._slots[b].shapes[i].filter = ACTIVE_FILTER

    def _deactivate(self, b: int, i: int, state: int) -> None:
        if self.state[b, i] == LANDED:
            self.n_landed[b] -= 1
        self.state[b, i] = state
        self.flying[b, i] = False
        self._fly_f[b, i] = 0.0
        if state == LANDED:
            self.n_landed[b] += 1
        self.vel[b, i] = 0.0
        self.vz[b, i] = 0.0
        self.yaw_rate[b, i] = 0.0
        self._slots[b].shapes[i].filter = INACTIVE_FILTER
        if state in (CRASHED, FAILED):
            self.z[b, i] = 0.0

    def fail(self, b: int, i: int) -> bool:
        """Drone ``i`` of world ``b`` fails (fault injection). False if it was already out."""
        if self.state[b, i] in (CRASHED, FAILED):
            return False
        self._deactivate(b, i, FAILED)
        return True

    # ---- step -------------------------------------------------------------------------------

    def step(self, cmd: np.ndarray) -> WorldEvents:
        """Advance every world one ``dt`` under normalised commands ``cmd`` ``(B, n, 4)`` = vx,
        vy, vz, yaw rate (finite, clipped to [-1, 1]; rows of out drones are ignored).

        Returns the step's `WorldEvents`.
        """
        cfg = self.cfg
        dt = cfg.dt
        took_off = None
        if np.count_nonzero(self.n_landed):
            to = self.state == LANDED
            to &= cmd[..., 2] > 0.0
            if np.count_nonzero(to):
                took_off = to
                for b, i in zip(*np.nonzero(to)):
                    self._take_off(int(b), int(i))
        flying = self.flying  # updated in place by the crash rule below, as the landing rule needs
        # Commanded rates (m/s, rad/s); zero for drones that are not flying.
        rates = cmd * self._rate_scale
        rates *= self._fly_f
        # Horizontal tracker: target speed clipped to max_speed, change to max_accel * dt.
        ms = cfg.max_speed
        v = rates[..., :2]
        sp = np.hypot(v[..., 0], v[..., 1])
        np.maximum(sp, ms, out=sp)
        np.divide(ms, sp, out=sp)
        v *= sp[..., None]
        vel0 = self.vel
        v -= vel0
        dn = np.hypot(v[..., 0], v[..., 1])
        lim = self._dv_lim
        np.maximum(dn, lim, out=dn)
        np.divide(lim, dn, out=dn)
        v *= dn[..., None]
        v += vel0  # non-flying rows: rates and vel are both 0
        self._vset[:, self._rows] = v
        self._hits.clear()
        self._dd_new.clear()
        self._physics()
        pv = self._vget[:, : 4 * self._nb].reshape(self.B, self._nb, 4)[:, self._rows]
        old_pos = self.pos
        self.pos = pos = np.ascontiguousarray(pv[..., :2])
        self.vel = vel = np.ascontiguousarray(pv[..., 2:4])  # out drones have no contacts: 0
        # Altitude and yaw: kinematic, rate-limited.
        d = pos - old_pos
        step_len = np.hypot(d[..., 0], d[..., 1])
        if not self.mode_2d:
            old_z = self.z
            z = rates[..., 2] * dt
            z += old_z
            np.minimum(z, cfg.max_altitude, out=z)
            np.maximum(z, 0.0, out=z)
            dz = z - old_z
            self.z = z
            self.vz = dz * (1.0 / dt)
            step_len = np.hypot(step_len, dz)
        self.path_length += step_len
        yr = np.ascontiguousarray(rates[..., 3])
        self.yaw_rate = yr
        yaw = yr * dt
        yaw += self.yaw
        yaw += math.pi
        np.remainder(yaw, _TWO_PI, out=yaw)
        yaw -= math.pi
        self.yaw = yaw
        for b, slot in enumerate(self._slots):
            if slot is not None and slot.ignored:
                self._vertical_contacts(b, slot.ignored)
        if not self.mode_2d and (np.count_nonzero(self.n_landed) or any(self._ground)):
            self._ground_contacts()
        coll = crashed = None
        hits, dd = self._hits, self._dd_new
        if hits or dd:
            coll = np.zeros((self.B, self.n), dtype=np.int64)
            for b, i in hits:
                coll[b, i] += 1
            for b, i, j in dd:
                coll[b, i] += 1
                coll[b, j] += 1
            coll[~(flying | (self.state == LANDED))] = 0
            self.collisions += coll
            self.total_collisions += coll.sum(axis=1)
            if cfg.collision_mode == "crash" and np.count_nonzero(coll):
                crashed = coll > 0
                for b, i in zip(*np.nonzero(crashed)):
                    self._deactivate(int(b), int(i), CRASHED)
            if not np.count_nonzero(coll):
                coll = None
        # Landing: at the ground and nearly still.
        landed = None
        if not self.mode_2d:
            low = self.z <= 0.0
            low &= flying
            if np.count_nonzero(low):
                low &= np.hypot(vel[..., 0], vel[..., 1]) <= cfg.land_speed
                if np.count_nonzero(low):
                    landed = low
                    for b, i in zip(*np.nonzero(low)):
                        self._deactivate(int(b), int(i), LANDED)
        return WorldEvents(took_off, landed, coll, crashed)

    def _physics(self) -> None:
        """Write velocities, run the substeps, read positions and velocities: every world."""
        each, step_c = lib.cpSpaceEachBody, lib.cpSpaceStep
        sub_dt, n_sub = self._sub_dt, self._n_sub
        if not self.built.all():
            raise RuntimeError(
                f"BatchWorld.step: worlds {np.flatnonzero(~self.built)[:8]} "
                "were never built (reset them first)"
            )
        if n_sub == 4:  # the default: unrolled (this loop is the per-world cost of a step)
            for cs, sa, sd, ga, gd in self._c_slots:
                sa.num = 0
                each(cs, SET_FN, sd)
                step_c(cs, sub_dt)
                step_c(cs, sub_dt)
                step_c(cs, sub_dt)
                step_c(cs, sub_dt)
                ga.num = 0
                each(cs, GET_FN, gd)
            return
        subs = range(n_sub)
        for cs, sa, sd, ga, gd in self._c_slots:
            sa.num = 0
            each(cs, SET_FN, sd)
            for _ in subs:
                step_c(cs, sub_dt)
            ga.num = 0
            each(cs, GET_FN, gd)

    def bare_step(self, b: int | None = None) -> None:
        """Only the pymunk substeps of one env step, of world ``b`` (every built world when
        None): the bench's bare physics."""
        for slot in self._slots if b is None else (self._slots[b],):
            if slot is not None:
                slot.bare_step(self._n_sub, self._sub_dt)

    def space(self, b: int) -> pymunk.Space:
        """World ``b``'s pymunk space (read it only)."""
        return self._slots[b].space


def _same_rows(a: slice | np.ndarray, b: slice | np.ndarray) -> bool:
    if isinstance(a, slice) or isinstance(b, slice):
        return a == b
    return bool(np.array_equal(a, b))


class WorldView:
    """World ``b`` of a `BatchWorld` seen as one world: ``(n, ...)`` arrays (read them only)."""

    def __init__(self, batch: BatchWorld, b: int) -> None:
        self._w, self._b = batch, b
        self.n, self.cfg, self.mode_2d = batch.n, batch.cfg, batch.mode_2d

    pos = property(lambda self: self._w.pos[self._b])
    vel = property(lambda self: self._w.vel[self._b])
    z = property(lambda self: self._w.z[self._b])
    vz = property(lambda self: self._w.vz[self._b])
    yaw = property(lambda self: self._w.yaw[self._b])
    yaw_rate = property(lambda self: self._w.yaw_rate[self._b])
    state = property(lambda self: self._w.state[self._b])
    flying = property(lambda self: self._w.flying[self._b])
    collisions = property(lambda self: self._w.collisions[self._b])
    path_length = property(lambda self: self._w.path_length[self._b])
    total_collisions = property(lambda self: int(self._w.total_collisions[self._b]))
    n_landed = property(lambda self: int(self._w.n_landed[self._b]))
    space = property(lambda self: self._w.space(self._b))

    @property
    def active(self) -> np.ndarray:
        """(n,) bool: flying drones."""
        return self.state == FLYING

    def bare_step(self) -> None:
        self._w.bare_step(self._b)
