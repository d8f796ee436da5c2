"""The GMP <-> AMP channel: latency, loss rate, FIFO per link, determinism."""

import numpy as np
import pytest
from swarmzoo.planners.comms import Channel
from swarmzoo.planners.messages import Heartbeat, MissionRequest


def hb(src="uav_0", dst="gmp", t=0.0, mid=0):
    return Heartbeat(src, dst, t, (0.0, 0.0, 0.0), mid, 0)


def test_latency_delivers_exactly_after_delay():
    ch = Channel(latency_s=0.3, loss_prob=0.0, rng=np.random.default_rng(0))
    ch.send(hb(t=1.0), now=1.0)
    assert ch.receive("gmp", 1.2) == []
    assert ch.receive("uav_0", 2.0) == []  # other destinations see nothing
    got = ch.receive("gmp", 1.3)
    assert len(got) == 1 and got[0].time_s == 1.0
    assert ch.receive("gmp", 5.0) == []  # delivered once


def test_zero_latency_delivers_same_step():
    ch = Channel(0.0, 0.0, np.random.default_rng(0))
    ch.send(hb(), 2.0)
    assert len(ch.receive("gmp", 2.0)) == 1


def test_loss_rate_statistically():
    n, p = 20000, 0.3
    ch = Channel(0.0, p, np.random.default_rng(1))
    kept = sum(ch.send(hb(t=float(i)), float(i)) for i in range(n))
    got = len(ch.receive("gmp", float(n)))
    assert got == kept
    rate = 1 - got / n
    sigma = (p * (1 - p) / n) ** 0.5
    assert abs(rate - p) < 4 * sigma
    assert ch.stats.dropped == n - kept and ch.stats.sent == n


def test_losses_are_independent():
    # Consecutive drops should follow p^2, not be correlated.
    ch = Channel(0.0, 0.5, np.random.default_rng(2))
    ok = np.array([ch.send(hb(t=float(i)), float(i)) for i in range(20000)])
    both_dropped = np.mean(~ok[1:] & ~ok[:-1])
    assert abs(both_dropped - 0.25) < 0.02


def test_fifo_per_link_with_jitter():
    ch = Channel(0.1, 0.0, np.random.default_rng(3), jitter_s=1.0)
    for i in range(200):
        ch.send(hb(t=i * 0.01, mid=i), i * 0.01)
        ch.send(MissionRequest("uav_1", "gmp", i * 0.01, i), i * 0.01)
    got = ch.receive("gmp", 100.0)
    a = [m.mission_id for m in got if m.src == "uav_0"]
    b = [m.mission_id for m in got if m.src == "uav_1"]
    assert a == list(range(200)) and b == list(range(200))


def test_same_seed_same_outcome_and_different_seed_differs():
    def run(seed):
        ch = Channel(0.05, 0.3, np.random.default_rng(seed), jitter_s=0.2)
        return [ch.send(hb(t=i * 0.1), i * 0.1) for i in range(300)]

    assert run(7) == run(7)
    assert run(7) != run(8)


@pytest.mark.parametrize(
    "kw", [{"latency_s": -1.0}, {"loss_prob": 1.0}, {"loss_prob": -0.1}, {"jitter_s": float("nan")}]
)
def test_bad_config_raises(kw):
    with pytest.raises(ValueError):
        Channel(**kw)


def test_send_rejects_non_message():
    with pytest.raises(TypeError):
        Channel().send("hello", 0.0)
