"""rerun recording: written without a viewer, read back, expected entities and events."""

import pytest

pytest.importorskip("rerun")

from swarmzoo.eval import rerun_log
from swarmzoo.eval.runner import run_episode


def test_recording_has_the_world_plan_and_events(tmp_path):
    path = tmp_path / "ep.rrd"
    rec = run_episode(
        "gmp_paper", "find_target_9x10", 0, record=rerun_log.RerunRecorder(path), max_steps=80
    )
    assert path.stat().st_size > 10_000
    ents = rerun_log.read_entities(path)
    for e in (
        "/world/zone",
        "/world/obstacles",
        "/world/takeoff",
        "/world/target",
        "/world/drones",
        "/world/heading",
        "/world/coverage",
        "/plan/mission_points",
        "/plan/voronoi",
        "/plan/samples",
        "/metrics/coverage",
        "/events/env",
        "/events/planner",
        "/world/camera/uav_0",
        "/world/trails/uav_1",
    ):
        assert e in ents, f"{e} missing from {sorted(ents)}"
    # A drone pose at reset, one per step and a final one at the end.
    assert ents["/world/drones"] == rec.steps + 2
    planner = rerun_log.read_text_log(path, "/events/planner")
    assert any("gmp" in line for line in planner)
    env_lines = rerun_log.read_text_log(path, "/events/env")
    assert any("took_off" in line for line in env_lines)
    assert env_lines[-1].startswith("end: success=")


def test_camera_cone_and_coverage_image_shapes():
    import numpy as np

    cone = rerun_log.camera_cone(np.array([1.0, 2.0, 1.3]), 0.0, 1.0, 3.0, n_arc=5)[0]
    assert cone.shape == (7, 3)
    assert np.allclose(cone[0], cone[-1]) and np.allclose(
        np.linalg.norm(cone[1:-1, :2] - [1, 2], axis=1), 3.0
    )
    cov = np.zeros((4, 5), bool)
    cov[0, 0] = True
    free = np.ones((4, 5), bool)
    free[3, 4] = False
    img = rerun_log.coverage_image(cov, free)
    # Row 0 of the grid (y smallest) is the image's bottom row.
    assert tuple(img[-1, 0]) == (60, 200, 90) and tuple(img[0, 4]) == (0, 0, 0)
