"""Crafted checkpoints: every malformed file is one ValueError naming the file and the entry,
found before anything is built from it; nothing from the file executes."""

from __future__ import annotations

import io
import json
import pickle
import time
import zipfile

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from swarmzoo.baselines.learned import REASSIGN_PPO_CHECKPOINT
from swarmzoo.baselines.learned_actor import TorchActor
from swarmzoo.baselines.learned_reassign import N_ACTIONS, N_DECISION_FEATURES
from swarmzoo.baselines.sb3_checkpoint import MAX_TOTAL_BYTES, read_checkpoint

GOOD = REASSIGN_PPO_CHECKPOINT
DIMS = (N_DECISION_FEATURES, "discrete", N_ACTIONS)


def _entries(path=GOOD) -> dict[str, bytes]:
    with zipfile.ZipFile(path) as zf:
        return {n: zf.read(n) for n in zf.namelist()}


def _write(path, entries: dict[str, bytes], compression=zipfile.ZIP_STORED):
    with zipfile.ZipFile(path, "w", compression=compression) as zf:
        for n, raw in entries.items():
            zf.writestr(n, raw)
    return path


def _pth(obj) -> bytes:
    buf = io.BytesIO()
    torch.save(obj, buf)
    return buf.getvalue()


def _sd() -> dict:
    return torch.load(io.BytesIO(_entries()["policy.pth"]), weights_only=True)


def refused(path, match: str) -> str:
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=match) as e:
        TorchActor.load(path, *DIMS)
    assert time.perf_counter() - t0 < 1.0
    assert str(path)[:100] in str(e.value) and len(str(e.value)) <= 1000
    return str(e.value)


class _Evil:
    def __reduce__(self):
        return (print, ("pwned",))


def _mutated(tmp_path, name: str, **replace) -> object:
    e = _entries()
    for k, v in replace.items():
        k = k.replace("__", ".").replace("_pth", ".pth")
        if v is None:
            e.pop(k)
        else:
            e[k] = v
    return _write(tmp_path / name, e)


def test_good_checkpoint_loads():
    actor = TorchActor.load(GOOD, *DIMS)
    assert actor.act(np.zeros(N_DECISION_FEATURES, np.float32)).shape == ()


def test_pickle_payload_is_refused_and_never_runs(tmp_path, capsys):
    raw = pickle.dumps({"mlp_extractor.policy_net.0.weight": _Evil()})
    refused(_mutated(tmp_path, "a.zip", policy_pth=raw), "policy.pth")
    refused(
        _mutated(tmp_path, "b.zip", policy_pth=_pth({"x": 1}).replace(b"x", b"x")), "policy.pth"
    )
    # A torch archive whose data.pkl reduces to a callable: weights_only refuses it.
    evil = _pth({"w": torch.zeros(1)})
    zin = zipfile.ZipFile(io.BytesIO(evil))
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zout:
        for n in zin.namelist():
            zout.writestr(n, pickle.dumps(_Evil()) if n.endswith("data.pkl") else zin.read(n))
    refused(_mutated(tmp_path, "c.zip", policy_pth=buf.getvalue()), "not a plain tensor file")
    assert "pwned" not in capsys.readouterr().out


def _corrupt_entry(p, entry: str, skip: int, n: int):
    """Zero ``n`` bytes of ``entry``'s compressed stream, ``skip`` bytes into it."""
    raw = bytearray(p.read_bytes())
    with zipfile.ZipFile(p) as zf:
        info = zf.getinfo(entry)
    start = info.header_offset + 30 + len(info.filename) + len(info.extra) + skip
    raw[start : start + n] = bytes(n)
    p.write_bytes(bytes(raw))
    return p


def test_corrupt_deflate_stream(tmp_path):
    p = _write(tmp_path / "d.zip", _entries(), zipfile.ZIP_DEFLATED)
    refused(_corrupt_entry(p, "policy.pth", 100, 64), "entry 'policy.pth' is corrupt")


def test_zip_bomb_refused_before_inflating(tmp_path):
    e = _entries()
    e["policy.optimizer.pth"] = bytes(MAX_TOTAL_BYTES + 1024)
    p = _write(tmp_path / "bomb.zip", e, zipfile.ZIP_DEFLATED)
    assert p.stat().st_size < 1_000_000
    refused(p, "uncompressed")


def test_entry_structure(tmp_path):
    refused(_mutated(tmp_path, "e1.zip", data=None), "lacks SB3's 'data'")
    refused(_mutated(tmp_path, "e2.zip", policy_pth=None), "lacks SB3's 'policy.pth'")
    e = _entries()
    e["../evil"] = b"x"
    refused(_write(tmp_path / "e3.zip", e), "unexpected entry")
    with zipfile.ZipFile(tmp_path / "e4.zip", "w") as zf:
        for n, raw in _entries().items():
            zf.writestr(n, raw)
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            zf.writestr("data", b"{}")
    refused(tmp_path / "e4.zip", "appears twice")
    (tmp_path / "e5.zip").write_bytes(b"PK\x05\x06" + bytes(18))
    with pytest.raises(ValueError, match="e5.zip"):
        TorchActor.load(tmp_path / "e5.zip", *DIMS)
    with pytest.raises(ValueError, match="is not a file|does not exist"):
        TorchActor.load(tmp_path, *DIMS)


def test_data_shape(tmp_path):
    refused(_mutated(tmp_path, "j1.zip", data=b"[1, 2]"), "not a JSON object")
    refused(_mutated(tmp_path, "j2.zip", data=b"[" * 100_000 + b"]" * 100_000), "not valid JSON")
    refused(_mutated(tmp_path, "j3.zip", data=b"\xff\xfe"), "not valid JSON")
    d = json.loads(_entries()["data"])
    d["observation_space"] = [1]
    refused(_mutated(tmp_path, "j4.zip", data=json.dumps(d).encode()), "observation_space")
    d = json.loads(_entries()["data"])
    d["observation_space"]["_shape"] = "114"
    refused(_mutated(tmp_path, "j5.zip", data=json.dumps(d).encode()), "observation shape")
    d = json.loads(_entries()["data"])
    d["action_space"] = {":type:": 5}
    refused(_mutated(tmp_path, "j6.zip", data=json.dumps(d).encode()), "action_space")


@pytest.mark.parametrize(
    "edit, match",
    [
        (
            lambda sd: sd.pop("mlp_extractor.policy_net.0.bias"),
            "lacks 'mlp_extractor.policy_net.0.bias'",
        ),
        (lambda sd: sd.pop("action_net.weight"), "lacks 'action_net.weight'"),
        (
            lambda sd: sd.update({"mlp_extractor.policy_net.2.weight": torch.zeros(64, 63)}),
            "policy_net.2",
        ),
        (lambda sd: sd.update({"action_net.bias": torch.zeros(3)}), "action_net"),
        (lambda sd: sd.update({"action_net.weight": sd["action_net.weight"].double()}), "float32"),
        (lambda sd: sd.update({"action_net.bias": torch.full((N_ACTIONS,), float("nan"))}), "NaN"),
        (lambda sd: sd.update({"extra.weight": torch.zeros(1)}), "unexpected entry"),
        (lambda sd: sd.update({"action_net.bias": [0.0] * N_ACTIONS}), "not a tensor"),
    ],
)
def test_state_dict_checks(tmp_path, edit, match):
    sd = _sd()
    edit(sd)
    refused(_mutated(tmp_path, "s.zip", policy_pth=_pth(sd)), match)


def test_state_dict_not_a_mapping(tmp_path):
    refused(_mutated(tmp_path, "l.zip", policy_pth=_pth([torch.zeros(2)])), "mapping")
    refused(_mutated(tmp_path, "n.zip", policy_pth=b"not a torch file"), "torch zip archive")


def test_read_checkpoint_returns_validated_bytes():
    ck = read_checkpoint(GOOD)
    assert set(ck.entries) >= {"data", "policy.pth"} and "action_net.weight" in ck.state_dict
    with zipfile.ZipFile(ck.as_zip()) as zf:
        assert zf.read("policy.pth") == ck.entries["policy.pth"]


@settings(
    max_examples=120,
    deadline=1500,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(data=st.data())
def test_property_checkpoint_bytes_error_contract(tmp_path, data):
    raw = bytearray(GOOD.read_bytes())
    mode = data.draw(st.sampled_from(["flip", "truncate", "entry"]))
    if mode == "flip":
        for _ in range(data.draw(st.integers(1, 8))):
            i = data.draw(st.integers(0, len(raw) - 1))
            raw[i] = data.draw(st.integers(0, 255))
        blob = bytes(raw)
    elif mode == "truncate":
        blob = bytes(raw[: data.draw(st.integers(0, len(raw)))])
    else:
        e = _entries()
        name = data.draw(st.sampled_from(sorted(e)))
        e[name] = data.draw(
            st.one_of(
                st.binary(max_size=200),
                st.just(_pth({"a": torch.ones(2)})),
                st.text(max_size=50).map(str.encode),
            )
        )
        buf = io.BytesIO()
        _write(buf, e, data.draw(st.sampled_from([zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED])))
        blob = buf.getvalue()
    p = tmp_path / "h.zip"
    p.write_bytes(blob)
    t0 = time.perf_counter()
    try:
        TorchActor.load(p, *DIMS)
    except ValueError as exc:
        assert "h.zip" in str(exc) and len(str(exc)) <= 1000
    assert time.perf_counter() - t0 < 1.0


@pytest.fixture(scope="module")
def sb3_ckpt(tmp_path_factory):
    import gymnasium as gym
    from stable_baselines3 import PPO
    from swarmzoo.training.checkpoints import save_checkpoint

    env = gym.make("Pendulum-v1")
    model = PPO(
        "MlpPolicy", env, n_steps=64, batch_size=32, policy_kwargs={"net_arch": [8]}, device="cpu"
    )
    path = save_checkpoint(model, tmp_path_factory.mktemp("sb3") / "m.zip")
    return path, env.observation_space, env.action_space


@pytest.mark.parametrize(
    "edit, match",
    [
        (lambda d: d.update(n_steps=10**9), "n_steps \\* n_envs"),
        (lambda d: d.update(n_envs="2"), "n_envs must be an int"),
        (lambda d: d.update(policy_kwargs={"net_arch": [10**6]}), "net_arch"),
        (lambda d: d.update(policy_kwargs={"net_arch": [16]}), "weights do not fit"),
        (lambda d: d.update(policy_kwargs=[1]), "policy_kwargs"),
        (lambda d: d.update(policy_kwargs={"features_extractor_class": "x"}), "policy_kwargs"),
    ],
)
def test_sb3_load_checks_what_it_builds(tmp_path, sb3_ckpt, edit, match):
    from swarmzoo.training.checkpoints import load_checkpoint

    path, o, a = sb3_ckpt
    e = _entries(path)
    d = json.loads(e["data"])
    edit(d)
    e["data"] = json.dumps(d).encode()
    bad = _write(tmp_path / "x.zip", e)
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=match):
        load_checkpoint(bad, "ppo", o, a)
    assert time.perf_counter() - t0 < 1.0


def test_sb3_load_refuses_pickle_payload_and_corrupt_deflate(tmp_path, sb3_ckpt):
    from swarmzoo.training.checkpoints import load_checkpoint

    path, o, a = sb3_ckpt
    e = _entries(path)
    e["policy.optimizer.pth"] = pickle.dumps(_Evil())
    with pytest.raises(ValueError, match="policy.optimizer.pth"):
        load_checkpoint(_write(tmp_path / "p.zip", e), "ppo", o, a)
    p = _corrupt_entry(
        _write(tmp_path / "z.zip", _entries(path), zipfile.ZIP_DEFLATED), "policy.pth", 50, 32
    )
    with pytest.raises(ValueError, match="corrupt"):
        load_checkpoint(p, "ppo", o, a)
    assert load_checkpoint(path, "ppo", o, a).policy is not None
