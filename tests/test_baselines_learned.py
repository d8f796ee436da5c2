"""The registered learned policies run the shipped checkpoints on Table I scenarios."""

from __future__ import annotations

import numpy as np
import pytest
from swarmzoo.baselines.learned import (
    CONTROLLER_CHECKPOINT,
    REASSIGN_CHECKPOINT,
    REASSIGN_PPO_CHECKPOINT,
)
from swarmzoo.baselines.learned_actor import TorchActor
from swarmzoo.baselines.learned_features import WaypointTracker, heading_to_world, n_features
from swarmzoo.baselines.registry import list_policies, make_team
from swarmzoo.envs.observation_layout import ObsLayout


@pytest.fixture
def _episode(play):
    def run(name: str, scenario: str, seed: int):
        m, run, _env = play(name, scenario, seed)
        return run, m

    return run


def test_registered():
    assert {"gmp_learned_controller", "learned_reassign", "learned_reassign_ppo"} <= set(
        list_policies()
    )


def test_gmp_learned_controller_completes_find_target(_episode):
    run, m = _episode("gmp_learned_controller", "find_target_9x10", 7)
    assert m["success"] and m["target_found"] and m["collisions"] == 0
    # the learned controller, not the scripted follower, flew the moves (on the drones)
    for a in ("uav_0", "uav_1"):
        amp = run.parties[a].amp
        assert type(amp.move_controller).__name__ == "LearnedMoveController"


@pytest.mark.parametrize("name", ["learned_reassign", "learned_reassign_ppo"])
def test_learned_reassign_completes_find_target(_episode, name):
    run, m = _episode(name, "find_target_9x10", 7)
    station = run.parties["gcs"]
    assert station.name == name and type(station).__name__ == "ReassignStation"
    assert m["target_found"] and m["success"]
    g = station.gmp
    assert g.decisions >= 1 and g.target_estimate is not None


def test_shipped_checkpoints_load_and_are_small():
    for path in (CONTROLLER_CHECKPOINT, REASSIGN_PPO_CHECKPOINT):
        assert path.is_file() and path.stat().st_size < 500_000
        assert path.with_suffix(".json").is_file()
    assert REASSIGN_CHECKPOINT.suffix == ".json" and REASSIGN_CHECKPOINT.stat().st_size < 100_000
    with pytest.raises(ValueError, match="observation shape"):
        TorchActor.load(CONTROLLER_CHECKPOINT, 7, "box", 4)
    with pytest.raises(ValueError, match="action space"):
        TorchActor.load(CONTROLLER_CHECKPOINT, n_features(ObsLayout(16, 3)), "discrete", 4)


def test_waypoint_tracker_and_heading_frame():
    tr = WaypointTracker(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]]), 1.3, 0.4)
    assert tr.index == 1 and not tr.is_final
    assert tr.distance_to_goal(np.array([0.0, 0.0])) == pytest.approx(3.0)
    tr.update(np.array([0.8, 0.1]))
    assert tr.is_final and tr.distance_to_goal(np.array([1.0, 0.0])) == pytest.approx(2.0)
    # forward in a drone facing +y is world +y; left is world -x
    np.testing.assert_allclose(
        heading_to_world(np.array([1, 0, 0, 0]), np.pi / 2)[:2], [0, 1], atol=1e-6
    )
    np.testing.assert_allclose(
        heading_to_world(np.array([0, 1, 0, 0]), np.pi / 2)[:2], [-1, 0], atol=1e-6
    )
    assert np.hypot(*heading_to_world(np.array([1, 1, 0, 0]), 0.3)[:2]) == pytest.approx(1.0)


def test_bad_checkpoint_fails_at_construction(tmp_path):
    bad = tmp_path / "bad.zip"
    bad.write_text("not a zip")
    with pytest.raises(ValueError, match="is not a zip file"):
        make_team("gmp_learned_controller", checkpoint=bad)
    with pytest.raises(ValueError, match="does not exist"):
        make_team("gmp_learned_controller", checkpoint=tmp_path / "missing.zip")
