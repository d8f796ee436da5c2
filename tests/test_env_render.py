"""`render_frame`: image shape and dtype, and things drawn where the world says they are."""

from __future__ import annotations

import math

import numpy as np
import pytest
from swarmzoo.envs.render import (
    BACKGROUND,
    CRASHED,
    HEADING,
    OBSTACLE,
    SEEN,
    TARGET,
    TARGET_FOUND,
    Canvas,
    agent_colors,
    render_frame,
)


def snapshot(**over):
    ny, nx = 40, 80  # 20 x 10 m zone, 0.25 m cells
    snap = {
        "zone_size": (20.0, 10.0),
        "obstacles": np.array([[15.0, 7.0, 0.4]]),
        "positions": np.array([[4.0, 3.0, 1.3], [12.0, 2.0, 1.3]]),
        "yaws": np.array([0.0, math.pi / 2]),
        "flight_states": ["flying", "flying"],
        "trajectories": [np.array([[1.0, 1.0], [4.0, 3.0]]), np.array([[12.0, 1.0], [12.0, 2.0]])],
        "coverage": np.zeros((ny, nx), dtype=bool),
        "free_mask": np.ones((ny, nx), dtype=bool),
        "cell_size": 0.25,
        "target": np.array([17.0, 2.0, 1.3]),
        "target_found": False,
        "takeoff_points": np.array([[1.0, 1.0], [12.0, 1.0]]),
        "camera_hfov": math.radians(84.0),
        "camera_range": 3.05,
        "drone_radius": 0.3,
        "time_s": 0.0,
        "agents": ["uav_0", "uav_1"],
    }
    snap.update(over)
    return snap


def pixel(img, xy, width_px=600, zone=(20.0, 10.0)):
    cv = Canvas(zone, width_px)
    r, c = cv.pixel_of(xy)
    return tuple(int(v) for v in img[r, c])


def test_shape_dtype_and_aspect():
    img = render_frame(snapshot())
    assert img.shape == (300, 600, 3) and img.dtype == np.uint8
    assert render_frame(snapshot(), width_px=200).shape == (100, 200, 3)
    tall = render_frame(
        snapshot(
            zone_size=(10.0, 20.0),
            coverage=np.zeros((80, 40), bool),
            free_mask=np.ones((80, 40), bool),
        ),
        100,
    )
    assert tall.shape == (200, 100, 3)


def test_drone_obstacle_and_background_pixels_where_expected():
    img = render_frame(snapshot())
    colors = agent_colors(2)
    assert pixel(img, (4.0, 3.0)) == tuple(colors[0])
    assert pixel(img, (12.0, 2.0)) == tuple(colors[1])
    assert pixel(img, (15.0, 7.0)) == OBSTACLE
    assert pixel(img, (15.0, 7.3)) == OBSTACLE  # inside the 0.4 m disc
    assert pixel(img, (8.0, 8.0)) == BACKGROUND  # empty, unseen
    # y up: a drone at y = 3 of a 10 m zone is drawn 70% of the way down the image
    r, c = Canvas((20.0, 10.0), 600).pixel_of((4.0, 3.0))
    assert (r, c) == (210, 120)


def test_coverage_overlay_and_target_colour_once_found():
    cov = np.zeros((40, 80), dtype=bool)
    cov[32, 8] = True  # cell x in [2, 2.25), y in [8, 8.25)
    img = render_frame(snapshot(coverage=cov))
    assert pixel(img, (2.12, 8.12)) == SEEN
    assert pixel(img, (2.6, 8.12)) == BACKGROUND
    assert pixel(img, (17.0, 2.0)) == TARGET
    assert pixel(render_frame(snapshot(target_found=True)), (17.0, 2.0)) == TARGET_FOUND
    assert pixel(render_frame(snapshot(target=None)), (17.0, 2.0)) == BACKGROUND


def test_crashed_drone_marked_differently_and_heading_drawn():
    img = render_frame(snapshot(flight_states=["crashed", "flying"]))
    assert pixel(img, (4.0, 3.0)) == CRASHED
    colors = agent_colors(2)
    assert pixel(img, (12.0, 2.0)) == tuple(colors[1])
    # drone 1 faces +y: its heading line is drawn just beyond the hull at (12, 2.45), not at (12, 1.55)
    assert pixel(img, (12.0, 2.45)) == HEADING
    assert pixel(img, (12.0, 1.55)) != HEADING


def test_camera_cone_edge_drawn_in_agent_colour():
    img = render_frame(snapshot(obstacles=np.zeros((0, 3)), target=None))
    c0 = tuple(agent_colors(2)[0])
    # drone 0 at (4, 3), yaw 0: the cone's arc crosses the heading axis at x = 4 + 3.05
    row, col = Canvas((20.0, 10.0), 600).pixel_of((4.0 + 3.05, 3.0))
    window = img[row - 1 : row + 2, col - 1 : col + 2].reshape(-1, 3)
    assert any(tuple(p) == c0 for p in window)


def test_many_agents_distinct_colours_and_bad_input():
    cols = agent_colors(40)
    assert len({tuple(c) for c in cols}) == 40
    with pytest.raises(ValueError, match="positions"):
        s = snapshot()
        del s["positions"]
        render_frame(s)
    with pytest.raises(ValueError, match="width_px"):
        render_frame(snapshot(), width_px=0)
