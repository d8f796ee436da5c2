"""Checkpoint validation: corrupt files and mismatched spaces give clear ValueErrors; nothing
from the file is unpickled."""

from __future__ import annotations

import json
import zipfile

import cloudpickle
import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from stable_baselines3 import PPO
from swarmzoo.training.checkpoints import load_checkpoint, save_checkpoint, validate_checkpoint

ARCH = {"net_arch": {"pi": [16], "vf": [16]}}


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    env = gym.make("Pendulum-v1")
    model = PPO(
        "MlpPolicy",
        env,
        n_steps=64,
        batch_size=32,
        n_epochs=1,
        policy_kwargs=ARCH,
        seed=3,
        device="cpu",
    )
    model.learn(64)
    path = save_checkpoint(model, tmp_path_factory.mktemp("ck") / "m.zip")
    obs = np.stack([env.observation_space.sample() for _ in range(8)])
    before = model.predict(obs, deterministic=True)[0]
    return path, env.observation_space, env.action_space, obs, before


def _rewrite(src, dst, drop=(), replace=None):
    replace = replace or {}
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for name in zin.namelist():
            if name in drop:
                continue
            zout.writestr(name, replace.get(name, zin.read(name)))
    return dst


def test_roundtrip_same_actions_without_unpickling(saved, monkeypatch):
    path, obs_space, act_space, obs, before = saved

    def refuse(*a, **k):
        raise AssertionError("cloudpickle.loads was called")

    monkeypatch.setattr(cloudpickle, "loads", refuse)
    model = load_checkpoint(path, "ppo", obs_space, act_space)
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], before)


def test_missing_and_not_zip(tmp_path, saved):
    _, o, a, *_ = saved
    with pytest.raises(ValueError, match="does not exist"):
        validate_checkpoint(tmp_path / "nope.zip", o, a)
    junk = tmp_path / "junk.zip"
    junk.write_bytes(b"this is not a zip at all" * 10)
    with pytest.raises(ValueError, match="not a zip"):
        validate_checkpoint(junk, o, a)
    with pytest.raises(ValueError, match="not a file"):
        validate_checkpoint(tmp_path, o, a)


def test_truncated_zip(tmp_path, saved):
    path, o, a, *_ = saved
    raw = path.read_bytes()
    bad = tmp_path / "trunc.zip"
    bad.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(ValueError, match="zip|corrupt"):
        validate_checkpoint(bad, o, a)


def test_corrupt_entry_crc(tmp_path, saved):
    path, o, a, *_ = saved
    raw = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as zf:
        info = zf.getinfo("policy.pth")
    start = info.header_offset + 30 + len(info.filename) + len(info.extra) + 40
    raw[start : start + 8] = bytes(8 * [0x5A])
    bad = tmp_path / "crc.zip"
    bad.write_bytes(bytes(raw))
    with pytest.raises(ValueError, match="corrupt"):
        load_checkpoint(bad, "ppo", o, a)


def test_missing_entries_and_bad_json(tmp_path, saved):
    path, o, a, *_ = saved
    with pytest.raises(ValueError, match="lacks SB3's 'policy.pth'"):
        validate_checkpoint(_rewrite(path, tmp_path / "a.zip", drop=("policy.pth",)), o, a)
    with pytest.raises(ValueError, match="lacks SB3's 'data'"):
        validate_checkpoint(_rewrite(path, tmp_path / "b.zip", drop=("data",)), o, a)
    bad = _rewrite(path, tmp_path / "c.zip", replace={"data": b"{not json"})
    with pytest.raises(ValueError, match="not valid JSON"):
        validate_checkpoint(bad, o, a)


def test_wrong_spaces(saved):
    path, o, a, *_ = saved
    with pytest.raises(ValueError, match="observation_space does not match.*_shape"):
        validate_checkpoint(path, spaces.Box(-1, 1, (4,), np.float32), a)
    with pytest.raises(ValueError, match="action_space does not match.*high"):
        validate_checkpoint(path, o, spaces.Box(-1, 1, (1,), np.float32))
    with pytest.raises(ValueError, match="action_space does not match.*:type:"):
        load_checkpoint(path, "ppo", o, spaces.Discrete(3))


def test_untrusted_pickled_entry_refused(tmp_path, saved):
    path, o, a, *_ = saved
    with zipfile.ZipFile(path) as zf:
        data = json.loads(zf.read("data"))
    data["evil"] = {":type:": "<class 'object'>", ":serialized:": "gAROLg=="}
    bad = _rewrite(path, tmp_path / "e.zip", replace={"data": json.dumps(data).encode()})
    with pytest.raises(ValueError, match="'evil' is a pickled object"):
        load_checkpoint(bad, "ppo", o, a)


def test_weights_that_do_not_fit(tmp_path, saved):
    path, o, a, *_ = saved
    other = PPO("MlpPolicy", gym.make("Pendulum-v1"), policy_kwargs={"net_arch": [8]}, device="cpu")
    other_path = save_checkpoint(other, tmp_path / "other.zip")
    with zipfile.ZipFile(other_path) as zf:
        weights = zf.read("policy.pth")
    bad = _rewrite(path, tmp_path / "w.zip", replace={"policy.pth": weights})
    with pytest.raises(ValueError, match="weights do not fit"):
        load_checkpoint(bad, "ppo", o, a)


def test_bad_algo_and_suffix(tmp_path, saved):
    path, o, a, *_ = saved
    with pytest.raises(ValueError, match="algo"):
        load_checkpoint(path, "dqn", o, a)
    with pytest.raises(ValueError, match=".zip"):
        save_checkpoint(None, tmp_path / "m.pt")
