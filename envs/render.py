"""Top-down RGB frames of the env's privileged snapshot, drawn with numpy alone.

`render_frame(env.unwrapped.snapshot())` returns a ``(H, W, 3)`` uint8 image (no display, no
matplotlib): the zone (unseen free area, camera coverage overlay), obstacles as filled discs,
the target (magenta, gold once found), takeoff points (hollow squares), trajectories as polylines,
and each drone as a disc in its own colour with a heading line and its camera cone outline.
Landed drones have a white core; crashed drones a red cross, failed drones are grey with a black
cross. World y points up, so image rows run from y = H (top) to y = 0 (bottom).
"""

from __future__ import annotations

import colorsys
import math
from typing import Any

import numpy as np

BACKGROUND = (236, 236, 236)  # free, not yet seen
SEEN = (196, 228, 196)  # free and seen by some camera
BLOCKED = BACKGROUND  # cell whose centre is inside an obstacle (the disc is drawn over it)
BORDER = (40, 40, 40)
OBSTACLE = (70, 70, 80)
TARGET = (220, 0, 220)
TARGET_FOUND = (255, 190, 0)
CRASHED = (230, 20, 20)
FAILED = (130, 130, 130)
HEADING = (20, 20, 20)
LANDED_CORE = (255, 255, 255)
_TAB10 = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (23, 190, 207),
    (188, 189, 34),
    (0, 90, 60),
]
REQUIRED_KEYS = (
    "zone_size",
    "obstacles",
    "positions",
    "yaws",
    "flight_states",
    "trajectories",
    "coverage",
    "free_mask",
    "cell_size",
    "target",
    "target_found",
    "takeoff_points",
    "camera_hfov",
    "camera_range",
    "drone_radius",
)


def agent_colors(n: int) -> np.ndarray:
    """``(n, 3)`` uint8 distinct colours: tab10 first, then golden-ratio hues."""
    cols = list(_TAB10[:n])
    for i in range(len(cols), n):
        r, g, b = colorsys.hsv_to_rgb((i * 0.618033988749895) % 1.0, 0.75, 0.85)
        cols.append((int(r * 255), int(g * 255), int(b * 255)))
    return np.array(cols, dtype=np.uint8).reshape(n, 3)


class Canvas:
    """An RGB image of the zone ``[0, W] x [0, H]`` with world-coordinate drawing primitives."""

    def __init__(self, zone_size: tuple[float, float], width_px: int) -> None:
        self.w, self.h = float(zone_size[0]), float(zone_size[1])
        self.scale = width_px / self.w  # pixels per metre
        self.width_px = int(width_px)
        self.height_px = max(1, round(self.h * self.scale))
        self.img = np.empty((self.height_px, self.width_px, 3), dtype=np.uint8)

    def to_px(self, xy: np.ndarray) -> np.ndarray:
        """World ``(..., 2)`` to continuous pixel coordinates ``(..., 2)`` as (column, row)."""
        xy = np.asarray(xy, dtype=np.float64)
        return np.stack((xy[..., 0] * self.scale, (self.h - xy[..., 1]) * self.scale), axis=-1)

    def pixel_of(self, xy: tuple[float, float]) -> tuple[int, int]:
        """``(row, col)`` of the pixel containing the world point ``xy``."""
        c, r = self.to_px(np.asarray(xy))
        return min(int(r), self.height_px - 1), min(int(c), self.width_px - 1)

    def put(
        self,
        cols: np.ndarray,
        rows: np.ndarray,
        color: tuple[int, int, int] | np.ndarray,
        width: int = 1,
    ) -> None:
        """Set the pixels at continuous ``(cols, rows)``; ``width`` > 1 thickens them into squares."""
        ci = np.floor(cols).astype(np.intp)
        ri = np.floor(rows).astype(np.intp)
        if width > 1:
            o = np.arange(width) - (width - 1) // 2
            ci = (ci[:, None, None] + o[None, None, :]).repeat(width, axis=1).ravel()
            ri = (ri[:, None, None] + o[None, :, None]).repeat(width, axis=2).ravel()
        ok = (ci >= 0) & (ci < self.width_px) & (ri >= 0) & (ri < self.height_px)
        self.img[ri[ok], ci[ok]] = color

    def disc(self, xy: np.ndarray, radius_m: float, color: Any, min_px: float = 1.0) -> None:
        """Filled disc: every pixel whose centre lies within the radius (at least ``min_px``)."""
        (cx, cy), rad = self.to_px(xy), max(radius_m * self.scale, min_px)
        c0, c1 = max(int(cx - rad), 0), min(int(cx + rad) + 1, self.width_px)
        r0, r1 = max(int(cy - rad), 0), min(int(cy + rad) + 1, self.height_px)
        if c0 >= c1 or r0 >= r1:
            return
        dc = np.arange(c0, c1) + 0.5 - cx
        dr = np.arange(r0, r1) + 0.5 - cy
        mask = dr[:, None] ** 2 + dc[None, :] ** 2 <= rad * rad
        self.img[r0:r1, c0:c1][mask] = color

    def polyline(self, pts: np.ndarray, color: Any, width: int = 1, closed: bool = False) -> None:
        """Straight segments between consecutive world points, sampled at sub-pixel spacing."""
        pts = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
        if closed and len(pts) > 2:
            pts = np.vstack((pts, pts[:1]))
        if len(pts) == 0:
            return
        px = self.to_px(pts)
        if len(px) == 1:
            self.put(px[:, 0], px[:, 1], color, width)
            return
        p0, seg = px[:-1], np.diff(px, axis=0)
        n = np.ceil(np.hypot(seg[:, 0], seg[:, 1]) * 1.5).astype(np.intp) + 1
        rep = np.repeat(np.arange(len(seg)), n)
        t = (np.arange(rep.size) - (np.cumsum(n) - n)[rep]) / np.maximum(n - 1, 1)[rep]
        q = p0[rep] + t[:, None] * seg[rep]
        self.put(q[:, 0], q[:, 1], color, width)

    def sector_outline(
        self, xy: np.ndarray, yaw: float, half_angle: float, radius_m: float, color: Any
    ) -> None:
        """Outline of a circular sector (camera cone): two edges and the arc."""
        n_arc = max(8, int(radius_m * self.scale * 2.0 * half_angle / 4.0) + 2)  # ~4 px per chord
        a = yaw + np.linspace(-half_angle, half_angle, n_arc)
        arc = np.c_[xy[0] + radius_m * np.cos(a), xy[1] + radius_m * np.sin(a)]
        self.polyline(np.vstack(([xy], arc, [xy])), color)

    def square_outline(
        self, xy: np.ndarray, half_m: float, color: Any, min_px: float = 3.0
    ) -> None:
        h = max(half_m, min_px / self.scale)
        x, y = xy
        self.polyline(
            np.array([[x - h, y - h], [x + h, y - h], [x + h, y + h], [x - h, y + h]]),
            color,
            closed=True,
        )


def _check(snapshot: dict, width_px: int) -> None:
    if not isinstance(snapshot, dict):
        raise TypeError(f"render_frame: snapshot must be a dict, got {type(snapshot).__name__}")
    missing = [k for k in REQUIRED_KEYS if k not in snapshot]
    if missing:
        raise ValueError(
            f"render_frame: snapshot lacks keys {missing}; required: {list(REQUIRED_KEYS)}"
        )
    if not isinstance(width_px, (int, np.integer)) or width_px < 16:
        raise ValueError(f"render_frame: width_px must be an int >= 16, got {width_px!r}")


def render_frame(snapshot: dict, width_px: int = 600) -> np.ndarray:
    """Draw ``env.unwrapped.snapshot()`` as a ``(H, width_px, 3)`` uint8 image, H from the zone aspect."""
    _check(snapshot, width_px)
    cv = Canvas(snapshot["zone_size"], int(width_px))
    _draw_grid(
        cv,
        np.asarray(snapshot["coverage"], bool),
        np.asarray(snapshot["free_mask"], bool),
        float(snapshot["cell_size"]),
    )
    pos = np.asarray(snapshot["positions"], dtype=np.float64).reshape(-1, 3)
    yaws = np.asarray(snapshot["yaws"], dtype=np.float64).reshape(-1)
    states = list(snapshot["flight_states"])
    colors = agent_colors(len(pos))
    faded = (colors.astype(np.float64) * 0.55 + 255 * 0.45).astype(np.uint8)
    for i, traj in enumerate(snapshot["trajectories"]):
        cv.polyline(np.asarray(traj, dtype=np.float64), faded[i])
    for i, p in enumerate(np.asarray(snapshot["takeoff_points"], dtype=np.float64).reshape(-1, 2)):
        cv.square_outline(p, 0.15, colors[i] if i < len(colors) else BORDER)
    for x, y, r in np.asarray(snapshot["obstacles"], dtype=np.float64).reshape(-1, 3):
        cv.disc(np.array([x, y]), r, OBSTACLE, min_px=1.5)
    hfov, rng_m, rad = (
        float(snapshot["camera_hfov"]),
        float(snapshot["camera_range"]),
        float(snapshot["drone_radius"]),
    )
    for i in range(len(pos)):
        if states[i] in ("flying", "landed"):
            cv.sector_outline(pos[i, :2], yaws[i], hfov / 2.0, rng_m, colors[i])
    target = snapshot["target"]
    if target is not None:
        t = np.asarray(target, dtype=np.float64)[:2]
        color = TARGET_FOUND if snapshot["target_found"] else TARGET
        cv.disc(t, 0.2, BORDER, min_px=5.0)
        cv.disc(t, 0.14, color, min_px=3.5)
    for i in range(len(pos)):
        _draw_drone(cv, pos[i, :2], yaws[i], rad, colors[i], states[i])
    img = cv.img
    img[0, :] = img[-1, :] = img[:, 0] = img[:, -1] = BORDER
    return img


def _draw_grid(cv: Canvas, coverage: np.ndarray, free: np.ndarray, cell: float) -> None:
    """Fill the zone: unseen free, seen, and blocked cells, one fancy-index lookup per pixel."""
    ny, nx = free.shape
    x = (np.arange(cv.width_px) + 0.5) / cv.scale
    y = cv.h - (np.arange(cv.height_px) + 0.5) / cv.scale
    ix = np.clip((x / cell).astype(np.intp), 0, nx - 1)
    iy = np.clip((y / cell).astype(np.intp), 0, ny - 1)
    state = np.where(free, np.where(coverage, 1, 0), 2).astype(np.intp)
    palette = np.array([BACKGROUND, SEEN, BLOCKED], dtype=np.uint8)
    cv.img[...] = palette[state[iy[:, None], ix[None, :]]]


def _draw_drone(
    cv: Canvas, xy: np.ndarray, yaw: float, radius: float, color: np.ndarray, state: str
) -> None:
    r = max(radius, 3.0 / cv.scale)
    if state in ("flying", "landed"):
        tip = xy + 2.0 * r * np.array([math.cos(yaw), math.sin(yaw)])
        cv.polyline(np.vstack((xy, tip)), HEADING, width=2)
        cv.disc(xy, r, BORDER, min_px=3.0)
        cv.disc(xy, r * 0.8, color, min_px=2.5)
        if state == "landed":
            cv.disc(xy, r * 0.35, LANDED_CORE, min_px=1.0)
        return
    cv.disc(xy, r, FAILED if state == "failed" else (60, 60, 60), min_px=3.0)
    cross = CRASHED if state == "crashed" else HEADING
    d = r * 1.2
    cv.polyline(np.array([xy + (-d, -d), xy + (d, d)]), cross, width=2)
    cv.polyline(np.array([xy + (-d, d), xy + (d, -d)]), cross, width=2)
