"""Contacts with landed drones: a drone that descends onto a landed teammate, or hovers inside
its hull below ``drone_overlap_dz``, collides with it (landed drones are out of pymunk, so the
world checks these pairs itself)."""

from __future__ import annotations

import numpy as np
import pytest
from swarmzoo.envs.events import events_of
from test_env_physics import flight, make, own_collisions

HOME_1 = np.array([6.0, 5.0])  # uav_1 stays landed here


def fly(env, obs, xy, z, steps, record=None):
    """Steer uav_0 (position feedback on its own observation) towards ``xy`` at altitude ``z``
    while uav_1 sends zero commands; returns the last observation and the step outputs."""
    L, p, vz_max = env.obs_layout, env.config.physics, env.config.physics.max_vz
    out = None
    for _ in range(steps):
        if "uav_0" not in env.agents:
            break
        pos, vel = L.get(obs["uav_0"], "pos"), L.get(obs["uav_0"], "vel")
        vxy = np.clip(2.0 * (np.asarray(xy) - pos[:2]) - vel[:2], -1, 1)
        vz = np.clip((z - pos[2]) / (vz_max * p.dt), -1, 1)
        obs, rew, _term, _trunc, inf = out = env.step(
            {"uav_0": np.array([vxy[0], vxy[1], vz, 0.0]), "uav_1": np.zeros(4)}
        )
        if record is not None:
            record.append((obs, rew, inf))
    return obs, out


def over_the_teammate(collision_mode, altitude):
    """uav_0 takes off at (4, 5), climbs to 1 m, then flies over uav_1's landed hull."""
    env, obs, _ = make(n=2, takeoff=((4.0, 5.0), tuple(HOME_1)), collision_mode=collision_mode)
    obs, _ = fly(env, obs, (4.0, 5.0), 1.0, 20)
    obs, _ = fly(env, obs, HOME_1 + (0.014, 0.0), 1.0, 60)
    assert np.hypot(*(env.obs_layout.get(obs["uav_0"], "pos")[:2] - HOME_1)) < 0.05
    assert own_collisions(env, "uav_0") == own_collisions(env, "uav_1") == 0
    obs, _ = fly(env, obs, HOME_1 + (0.014, 0.0), altitude, 30)
    return env, obs


def test_hovering_above_the_overlap_height_is_no_contact():
    env, obs = over_the_teammate("crash", 0.6)
    assert env.obs_layout.get(obs["uav_0"], "pos")[2] == pytest.approx(0.6, abs=1e-3)
    assert flight(env, "uav_0") == "flying" and flight(env, "uav_1") == "landed"
    assert own_collisions(env, "uav_0") == own_collisions(env, "uav_1") == 0


def test_descending_onto_a_landed_teammate_crashes_both():
    env, obs = over_the_teammate("crash", 0.6)
    steps = []
    fly(env, obs, HOME_1 + (0.014, 0.0), 0.0, 20, record=steps)
    # The contact begins as uav_0 comes within 0.4 m of the ground above uav_1's hull.
    hit = next(k for k, (_, _, inf) in enumerate(steps) if "collision" in events_of(inf["uav_0"]))
    obs, rew, inf = steps[hit]
    assert events_of(inf["uav_0"]) == ["collision", "crashed"]
    assert events_of(inf["uav_1"]) == ["collision", "crashed"]
    assert rew["uav_0"] < -1.0 and rew["uav_1"] < -1.0  # the collision and the crash terms
    assert flight(env, "uav_0") == flight(env, "uav_1") == "crashed"
    assert env.episode_metrics()["drones_crashed"] == 2 and not env.episode_metrics()["success"]
    z_prev = env.obs_layout.get(steps[hit - 1][0]["uav_0"], "pos")[2]
    assert 0.4 <= z_prev < 0.6


def test_hovering_inside_a_landed_hull_counts_one_contact():
    # Penalty mode: the hover at 0.15 m, 0.014 m off the landed drone's centre, is one contact
    # of both drones (counted when it begins, not once per step); the landed drone stays landed.
    env, obs = over_the_teammate("penalty", 0.15)
    assert env.obs_layout.get(obs["uav_0"], "pos")[2] == pytest.approx(0.15, abs=1e-3)
    assert own_collisions(env, "uav_0") == own_collisions(env, "uav_1") == 1
    assert flight(env, "uav_0") == "flying" and flight(env, "uav_1") == "landed"
    # Leaving the hull and coming back is a second contact.
    obs, _ = fly(env, obs, HOME_1 + (1.5, 0.0), 0.15, 40)
    obs, _ = fly(env, obs, HOME_1, 0.15, 40)
    assert own_collisions(env, "uav_0") == own_collisions(env, "uav_1") == 2


def test_flying_low_beside_a_landed_teammate_is_no_contact():
    env, obs, _ = make(n=2, takeoff=((4.0, 5.0), tuple(HOME_1)), collision_mode="crash")
    obs, _ = fly(env, obs, (4.0, 5.0), 0.15, 20)
    obs, _ = fly(env, obs, HOME_1 - (0.65, 0.0), 0.15, 80)  # hull gap 0.05 m
    gap = np.hypot(*(env.obs_layout.get(obs["uav_0"], "pos")[:2] - HOME_1))
    assert gap == pytest.approx(0.65, abs=0.02)
    assert own_collisions(env, "uav_0") == own_collisions(env, "uav_1") == 0
    assert flight(env, "uav_0") == "flying" and flight(env, "uav_1") == "landed"
