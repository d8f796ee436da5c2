"""One world's pymunk space: walls, obstacles and drone bodies, and the C views onto its bodies.

`build_space` builds the space of one world of `swarmzoo.envs.batch_world.BatchWorld` from its
layout: the zone's walls (thin segments whose inner face is the zone edge), the obstacles
(static circles) and one dynamic circle per drone (infinite moment: no rotation) on its takeoff
point, in that order (pymunk lists bodies in insertion order, so every world of a batch lists its
drones in the same rows). `Slot` holds what `BatchWorld` steps a world with: the space, the drone
shapes, and the cffi arrays through which one batched call writes every body's velocity from a
row of a numpy array and one reads positions and velocities back into another (pymunk's
``pymunk.batch`` functions, called through its cffi ``lib`` without their Python wrappers).
"""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pymunk.batch as pb
from pymunk._chipmunk import ffi, lib

CT_DRONE, CT_OBSTACLE, CT_WALL = 1, 2, 3
#: The shape filter of a flying drone (collides with everything) and of one that is out of all
#: collisions (landed, crashed or failed).
ACTIVE_FILTER = pymunk.ShapeFilter(categories=0b1, mask=pymunk.ShapeFilter.ALL_MASKS())
INACTIVE_FILTER = pymunk.ShapeFilter(categories=0, mask=0)
_POS_VEL = pb.BodyFields.POSITION | pb.BodyFields.VELOCITY
_VEL = pb.BodyFields.VELOCITY
#: The C iterators that write and read every body of a space in one call.
SET_FN = ffi.addressof(lib, "pmSpaceBodySetIteratorFuncBatched")
GET_FN = ffi.addressof(lib, "pmSpaceBodyGetIteratorFuncBatched")
#: Spare floats per read buffer: pymunk's push grows an array 2 floats before it is full.
READ_SLACK = 4


def build_space(
    zone: tuple[float, float], obstacles: np.ndarray, takeoff: np.ndarray, drone_radius: float
) -> tuple[pymunk.Space, list[pymunk.Body], list[pymunk.Circle]]:
    """A fresh space with the zone's walls, the ``(M, 3)`` obstacle circles and one drone body
    per ``(n, 2)`` takeoff point; returns ``(space, drone bodies, drone shapes)`` (shape ``i``
    carries ``drone_index = i``)."""
    space = pymunk.Space()
    space.gravity = (0.0, 0.0)
    space.damping = 1.0
    space.collision_slop = 0.005  # metres (pymunk's default 0.1 assumes pixel units)
    space.collision_bias = 1e-6  # push overlapping shapes apart within a few substeps
    W, H = float(zone[0]), float(zone[1])
    sb = space.static_body
    wall_r = 0.05  # walls: thin segments on the boundary (inner face on the zone edge)
    corners = [
        (-wall_r, -wall_r),
        (W + wall_r, -wall_r),
        (W + wall_r, H + wall_r),
        (-wall_r, H + wall_r),
    ]
    for a, c in zip(corners, corners[1:] + corners[:1]):
        seg = pymunk.Segment(sb, a, c, wall_r)
        seg.collision_type = CT_WALL
        seg.elasticity, seg.friction = 0.0, 0.0
        space.add(seg)
    for x, y, r in np.asarray(obstacles, dtype=np.float64).reshape(-1, 3):
        circ = pymunk.Circle(sb, float(r), (float(x), float(y)))
        circ.collision_type = CT_OBSTACLE
        circ.elasticity, circ.friction = 0.0, 0.0
        space.add(circ)
    bodies, shapes = [], []
    for i, (x, y) in enumerate(takeoff):
        body = pymunk.Body(1.0, math.inf)
        body.position = (float(x), float(y))
        shape = pymunk.Circle(body, drone_radius)
        shape.collision_type = CT_DRONE
        shape.elasticity, shape.friction = 0.0, 0.0
        shape.drone_index = i
        space.add(body, shape)
        bodies.append(body)
        shapes.append(shape)
    return space, bodies, shapes


def body_order(space: pymunk.Space, bodies: list[pymunk.Body]) -> np.ndarray:
    """``(bodies in the space,)``: the drone index of each body in the order the batch functions
    list them (-1 for a body that is not a drone, such as the static body)."""
    buf = pb.Buffer()
    pb.get_space_bodies(space, pb.BodyFields.BODY_ID, buf)
    ids = np.frombuffer(buf.int_buf(), dtype=np.uintp)
    id_to_drone = {body.id: i for i, body in enumerate(bodies)}
    return np.array([id_to_drone.get(int(k), -1) for k in ids])


class Slot:
    """One world's pymunk space and the cffi views that read and write its bodies."""

    def __init__(
        self,
        space: pymunk.Space,
        shapes: list[pymunk.Circle],
        vset_row: np.ndarray,
        vget_row: np.ndarray,
        int_arr: object,
    ) -> None:
        self.space = space
        self.cspace = space._space
        self.shapes = shapes
        self.keep = (vset_row, vget_row)  # the numpy rows the C arrays point into
        self.set_arr = ffi.new("pmFloatArray *")
        self.set_arr.arr = ffi.from_buffer("cpFloat[]", vset_row)
        self.set_arr.max = self.set_arr.num = len(vset_row)
        self.get_arr = ffi.new("pmFloatArray *")
        self.get_arr.arr = ffi.from_buffer("cpFloat[]", vget_row)
        self.get_arr.max = len(vget_row)
        self.get_arr.num = 0
        self.set_data = ffi.new("pmBatchedData *")
        self.set_data.fields = _VEL.value
        self.set_data.floatArray = self.set_arr
        self.set_data.intArray = int_arr
        self.get_data = ffi.new("pmBatchedData *")
        self.get_data.fields = _POS_VEL.value
        self.get_data.floatArray = self.get_arr
        self.get_data.intArray = int_arr
        self.ignored: set[tuple[int, int]] = set()  # drone pairs overlapping in xy, apart in z

    @property
    def c_handles(self) -> tuple:
        """``(cspace, set_arr, set_data, get_arr, get_data)``: what one physics step calls with."""
        return (self.cspace, self.set_arr, self.set_data, self.get_arr, self.get_data)

    def bare_step(self, n_sub: int, sub_dt: float) -> None:
        """``n_sub`` pymunk substeps of ``sub_dt`` of this world, nothing else."""
        step_c, cspace = lib.cpSpaceStep, self.cspace
        for _ in range(n_sub):
            step_c(cspace, sub_dt)
