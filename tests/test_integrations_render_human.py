"""``render_mode="human"``: a pygame window under SDL's dummy video driver; PettingZoo's
render_test."""

from __future__ import annotations

import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")

import numpy as np
import pytest
from pettingzoo.test import render_test
from swarmzoo.envs import uav_swarm_v2
from swarmzoo.envs.render_window import RenderWindow


def test_human_mode_draws_the_rgb_frame_into_a_window():
    env = uav_swarm_v2.parallel_env("find_target_9x10", render_mode="human")
    ref = uav_swarm_v2.parallel_env("find_target_9x10", render_mode="rgb_array")
    env.reset(seed=1)
    ref.reset(seed=1)
    win = env._window  # human mode draws at reset and at every step, as PettingZoo's envs do
    assert win.is_open and win.frames_shown == 1
    for k in range(3):
        # The drones fly; the (mute) station's empty action is left out.
        acts = {a: np.array([0.5, 0.2, 1.0, 0.0], np.float32) for a in env.live_drones}
        assert env.agents == [*env.live_drones, "gcs"]
        env.step(acts)
        ref.step(acts)
        assert win.frames_shown == 2 + k
        np.testing.assert_array_equal(win.pixels(), ref.render())
    assert env.render() is None and win.frames_shown == 5
    env.close()
    assert not win.is_open and getattr(env, "_window", None) is None


def test_pettingzoo_render_test_passes():
    assert "human" in uav_swarm_v2.parallel_env("find_target_9x10").metadata["render_modes"]
    render_test(
        lambda render_mode=None: uav_swarm_v2.env("find_target_9x10", render_mode=render_mode)
    )


def test_bad_render_mode_and_frames_are_refused():
    with pytest.raises(ValueError, match="render_mode"):
        uav_swarm_v2.parallel_env("find_target_9x10", render_mode="window")
    win = RenderWindow(fps=1000)
    with pytest.raises(ValueError, match="uint8"):
        win.show(np.zeros((4, 4), np.uint8))
    with pytest.raises(RuntimeError, match="not open"):
        win.pixels()
    with pytest.raises(ValueError, match="fps"):
        RenderWindow(fps=0)
