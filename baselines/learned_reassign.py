"""``learned_reassign``: the swarm picks its next mission point one decision at a time.

`DispatchGmp` (``swarmzoo.planners.dispatch``) runs the paper's mission points and
hands them out one at a time; this module holds what the chooser sees and the policy around it.
`ReassignStation` is the ground station both the policy and the training env
(``swarmzoo.training.reassign_env``) drive: the dispatching GMP with the chooser; each drone runs
the scripted AMP and flight controller, and they talk over the env's channel, as
``gmp_paper``'s parties do. Explore ends as soon as the GMP's own coverage estimate (built only from what it
hears on the channel: reported positions and completed scans, `DispatchGmp.estimated_coverage`)
reaches the coverage goal plus a margin (everyone lands where it is). The env's ground-truth
coverage is not observed (``uav_swarm_v2``); v0's policy read it.

**Decision** (action ``i`` of ``N_ACTIONS = 2 * N_CANDIDATES``): candidate ``i % N_CANDIDATES``
of the deciding drone's nearest free points, with a 360° scan if ``i < N_CANDIDATES`` or as a
fly-through otherwise; actions of missing candidates are masked.

**Decision features** (`decision_features`, lengths scaled by S = max(W, H)): the drone's
position, progress (points left, free points, live drones, time, mission kind, landed, team
coverage), then per candidate (nearest first): offset, distance, *teammate advantage* (how much
closer the nearest teammate, or the point it is heading to, is), local density of free points,
isolation, distance to home, estimated unseen fraction around it, flown-through flag; then up to
``N_MATES`` teammates (position and claimed point). The learned chooser is a MaskablePPO policy
over these; ``"greedy"`` (nearest, scan) and ``"value"`` (most unseen area per metre) are
scripted ablations.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from swarmzoo.baselines.feature_layout import FeatureLayout
from swarmzoo.baselines.gmp_parties import AmpDrone, GmpStation
from swarmzoo.baselines.protocol import Team
from swarmzoo.envs.brief import MissionBrief
from swarmzoo.planners.amp import AmpParams
from swarmzoo.planners.dispatch import STOP_MARGIN, DispatchGmp
from swarmzoo.planners.gmp import GmpParams

N_CANDIDATES = 8
N_ACTIONS = 2 * N_CANDIDATES
N_MATES = 5
#: The team-progress fields of a decision's features (module docstring), in vector order.
GLOBAL = FeatureLayout(
    (
        ("pos", 2),
        ("points_left", 1),
        ("free_points", 1),
        ("live", 1),
        ("time", 1),
        ("explore", 1),
        ("landed", 1),
        ("coverage", 1),
    )
)
#: One candidate point's fields (nearest candidate first; zeros for a missing one).
CANDIDATE = FeatureLayout(
    (
        ("valid", 1),
        ("offset", 2),
        ("distance", 1),
        ("mate_advantage", 1),
        ("density", 1),
        ("isolation", 1),
        ("home_distance", 1),
        ("unseen", 1),
        ("flown", 1),
    )
)
#: One teammate's fields (nearest first; zeros for a missing one).
MATE = FeatureLayout((("valid", 1), ("offset", 2), ("claim_offset", 2)))
#: The whole decision vector: the global fields, the candidates, the teammates.
DECISION = FeatureLayout(
    (
        *((name, sl.stop - sl.start) for name, sl in GLOBAL.slices.items()),
        ("candidates", N_CANDIDATES * CANDIDATE.size),
        ("mates", N_MATES * MATE.size),
    )
)
N_DECISION_FEATURES = DECISION.size


def decision_features(gmp: DispatchGmp, a: str, now: float) -> tuple[np.ndarray, np.ndarray]:
    """``(features, mask)`` of ``a``'s decision (see the module docstring and `DECISION`)."""
    b = gmp.brief
    W, H = b.zone_size
    S = max(W, H)
    pts = gmp.plan.mission_points
    k = len(pts)
    pos = gmp.position[a]
    free = gmp.free_points()
    cands = gmp.candidates(a, N_CANDIDATES)
    mates = [m for m in gmp.live() if m != a]
    anchors = np.array(
        [pts[gmp.claims[m]] if gmp.claims[m] is not None else gmp.position[m] for m in mates]
    ).reshape(-1, 2)
    f = np.zeros(N_DECISION_FEATURES, dtype=np.float32)
    f[DECISION["pos"]] = pos[0] / W, pos[1] / H
    f[DECISION["points_left"]] = (k - len(gmp.scanned)) / k
    f[DECISION["free_points"]] = len(free) / k
    f[DECISION["live"]] = len(gmp.live()) / b.n_agents
    f[DECISION["time"]] = min(now / (b.max_steps * b.dt), 1.0)
    f[DECISION["explore"]] = 1.0 if b.mission == "explore" else 0.0
    f[DECISION["landed"]] = 1.0 if gmp.needs_takeoff[a] else 0.0
    f[DECISION["coverage"]] = gmp.coverage
    mask = np.zeros(N_ACTIONS, dtype=bool)
    free_pts = pts[free] if free else np.zeros((0, 2))
    home = np.asarray(b.takeoff_point(a))
    cand = DECISION.get(f, "candidates").reshape(N_CANDIDATES, CANDIDATE.size)  # a view of f
    for r, pid in enumerate(cands):
        c = pts[pid]
        d = float(np.hypot(*(c - pos)))
        mate_d = float(np.min(np.hypot(*(anchors - c).T))) if len(anchors) else S
        dd = np.hypot(*(free_pts - c).T)
        others = dd[dd > 1e-9]
        row = cand[r]
        row[CANDIDATE["valid"]] = 1.0
        row[CANDIDATE["offset"]] = (c[0] - pos[0]) / S, (c[1] - pos[1]) / S
        row[CANDIDATE["distance"]] = d / S
        row[CANDIDATE["mate_advantage"]] = np.clip((mate_d - d) / S, -1, 1)
        row[CANDIDATE["density"]] = np.sum(dd < 4.0) / 8.0
        row[CANDIDATE["isolation"]] = (others.min() if others.size else S) / S
        row[CANDIDATE["home_distance"]] = float(np.hypot(*(c - home))) / S
        row[CANDIDATE["unseen"]] = gmp.unseen_near(c)
        row[CANDIDATE["flown"]] = 1.0 if pid in gmp.flown else 0.0
        mask[r] = True
        mask[r + N_CANDIDATES] = not gmp.reopened
    rows = DECISION.get(f, "mates").reshape(N_MATES, MATE.size)  # a view of f
    order = (
        np.argsort(np.hypot(*(np.array([gmp.position[m] for m in mates]).reshape(-1, 2) - pos).T))
        if mates
        else []
    )
    for row, m_i in zip(rows, list(order)[:N_MATES]):
        mp, an = gmp.position[mates[int(m_i)]], anchors[int(m_i)]
        row[MATE["valid"]] = 1.0
        row[MATE["offset"]] = (mp[0] - pos[0]) / S, (mp[1] - pos[1]) / S
        row[MATE["claim_offset"]] = (an[0] - pos[0]) / S, (an[1] - pos[1]) / S
    np.clip(f, -1.0, 1.0, out=f)
    return f, mask


Chooser = Callable[[np.ndarray, np.ndarray], int]


def value_greedy(f: np.ndarray, mask: np.ndarray, d0: float = 0.1, scan_above: float = 0.5) -> int:
    """Scripted ablation: the candidate with the most estimated unseen area per distance,
    scanned only where more than ``scan_above`` of its surroundings is unseen."""
    c = DECISION.get(f, "candidates").reshape(N_CANDIDATES, CANDIDATE.size)
    unseen, dist = c[:, CANDIDATE.index("unseen")], c[:, CANDIDATE.index("distance")]
    score = np.where(mask[:N_CANDIDATES], (unseen + 1e-3) / (dist + d0), -np.inf)
    r = int(np.argmax(score))
    return r if (unseen[r] > scan_above or not mask[r + N_CANDIDATES]) else r + N_CANDIDATES


def teacher_choice(f: np.ndarray, mask: np.ndarray) -> int:
    """The scripted teacher of ``learned_reassign`` (its imitation warm start, and the registered
    ``learned_reassign_teacher``): the point with the most estimated unseen area per metre
    (`value_greedy`); on Explore scanned where more than 85% of its surroundings is unseen, on
    Find Target always flown through (until flown points are re-opened)."""
    explore = f[DECISION.index("explore")] > 0.5
    return value_greedy(f, mask, scan_above=0.85 if explore else 2.0)


class ReassignStation(GmpStation):
    """The ground station of the reassignment teams: `DispatchGmp` on the station's radio and a
    chooser. ``begin_step`` reads the messages and updates the GMP; ``pending`` lists the
    decisions due; ``decide`` applies one; ``end_step`` returns the station's action. `act` does
    the four with the chooser; the training env (``swarmzoo.training.reassign_env``) drives them
    itself."""

    def __init__(
        self,
        seed: int,
        chooser: Chooser,
        gmp_params: GmpParams | None = None,
        name: str = "learned_reassign",
    ) -> None:
        def make_gmp(brief: MissionBrief, radio: Any, s: int) -> DispatchGmp:
            return DispatchGmp(brief, radio, s, gmp_params)

        super().__init__(seed, make_gmp, name)
        self._choose = chooser
        self.now = 0.0

    def begin_step(self, observation: np.ndarray, info: dict) -> None:
        if self.gmp is None:
            raise RuntimeError(f"{self.name}: act() before reset()")
        lay = self.layout
        if np.shape(observation) != (lay.size,):
            raise ValueError(
                f"{self.name} at gcs: observation has shape {np.shape(observation)}, "
                f"expected ({lay.size},)"
            )
        now = self.now = float(lay.get(observation, "elapsed")[0])
        self.radio.ingest(lay.get(observation, "packets"))
        g = self.gmp
        g.step(now)
        g.coverage = g.estimated_coverage()
        if (
            self.brief.mission == "explore"
            and not g.search_over
            and g.coverage >= min(1.0, self.brief.coverage_goal + STOP_MARGIN)
        ):
            g.stop_search(now)

    def pending(self) -> list[str]:
        return self.gmp.pending(self.now)

    def features(self, a: str) -> tuple[np.ndarray, np.ndarray]:
        return decision_features(self.gmp, a, self.now)

    def decide(self, a: str, action: int) -> None:
        """Apply action ``action`` (see the module docstring) for drone ``a``."""
        cands = self.gmp.candidates(a, N_CANDIDATES)
        rank, scan = int(action) % N_CANDIDATES, int(action) < N_CANDIDATES
        if not 0 <= int(action) < N_ACTIONS or rank >= len(cands):
            raise ValueError(
                f"decision for {a}: action {action} invalid with {len(cands)} "
                f"candidates (allowed: rank < {len(cands)}, +{N_CANDIDATES} to fly "
                "through)"
            )
        self.gmp.assign_point(a, cands[rank], self.now, scan=scan)

    def end_step(self) -> np.ndarray:
        k = self.brief.comms.comm_dim
        out = self.radio.outbox()
        return out if not k else np.concatenate([np.zeros(k, dtype=np.float32), out])

    def act(self, observation: np.ndarray, info: dict) -> np.ndarray:
        self.begin_step(observation, info)
        while pending := self.pending():  # one at a time: each decision changes the pool
            f, m = self.features(pending[0])
            self.decide(pending[0], self._choose(f, m))
        return self.end_step()

    def debug_state(self) -> dict[str, Any]:
        g = self.gmp
        if g is None:
            return {}
        return {
            "samples": g.plan.samples,
            "labels": g.plan.labels,
            "mission_points": g.plan.mission_points,
            "routes": g.plan.routes,
            "events": list(g.events),
            "visited": sorted(g.scanned | g.flown),
            "lost": sorted(g.lost),
            "claims": dict(g.claims),
            "plan_cpu_ms": 1000.0 * g.plan.cpu_s,
            "messages_sent": dict(self.radio.sent),
        }


def make_chooser(chooser: str | Chooser, checkpoint: str | Path | None = None) -> Chooser:
    """The chooser named ``chooser`` (``"learned"`` loads ``checkpoint``: a scorer ``.json``,
    `swarmzoo.baselines.reassign_scorer`, or a MaskablePPO ``.zip``)."""
    if chooser == "greedy":
        return lambda f, m: 0
    if chooser == "value":
        return value_greedy
    if chooser == "teacher":
        return teacher_choice
    if chooser == "noscan":
        return lambda f, m: N_CANDIDATES if m[N_CANDIDATES] else 0
    if chooser == "learned":
        if checkpoint is None:
            raise ValueError("learned_reassign: checkpoint is required for the 'learned' chooser")
        if str(checkpoint).endswith(".json"):  # the scorer (swarmzoo-train reassign_cem)
            from swarmzoo.baselines.reassign_scorer import load_scorer

            return load_scorer(checkpoint)
        from swarmzoo.baselines.learned_actor import TorchActor

        actor = TorchActor.load(checkpoint, N_DECISION_FEATURES, "discrete", N_ACTIONS)
        return lambda f, m: int(actor.act(f, m))
    if callable(chooser):
        return chooser
    raise ValueError(
        f"chooser: {chooser!r}; allowed 'learned', 'greedy', 'value', 'teacher', 'noscan' or "
        "a callable"
    )


def reassign_team(
    name: str,
    chooser: str | Chooser = "learned",
    checkpoint: str | Path | None = None,
    gmp_params: GmpParams | None = None,
    amp_params: AmpParams | None = None,
) -> Team:
    """The `Team` of ``learned_reassign`` / ``learned_reassign_ppo`` / the teacher: the station
    runs `ReassignStation` with the chooser, each drone the scripted AMP (the GMP's protocol)."""
    choose = make_chooser(chooser, checkpoint)
    gp = gmp_params or GmpParams()
    proto = gp.protocol or "heartbeat"
    gp = dataclasses.replace(gp, protocol=proto)
    ap = amp_params or AmpParams()
    if ap.protocol is not None and ap.protocol != proto:
        raise ValueError(
            f"{name}: amp_params.protocol={ap.protocol!r} and gmp_params.protocol={proto!r} must "
            "agree (the GMP and the AMPs speak one protocol)"
        )
    ap = dataclasses.replace(ap, protocol=proto)

    def station(seed: int) -> ReassignStation:
        return ReassignStation(seed, choose, gp, name)

    def drone(agent: str, seed: int) -> AmpDrone:
        return AmpDrone(agent, ap, None, gp.clearance_margin_m)

    return Team(name, drone, station, {"packets": True})


def make_learned_reassign_teacher(**kwargs: Any) -> Team:
    """``learned_reassign_teacher``: `ReassignStation` driven by `teacher_choice` (no torch)."""
    unknown = sorted(set(kwargs) - {"gmp_params", "amp_params"})
    if unknown:
        raise TypeError(
            f"learned_reassign_teacher: unknown keyword arguments {unknown}; "
            f"allowed: ['gmp_params', 'amp_params']"
        )
    return reassign_team("learned_reassign_teacher", "teacher", **kwargs)
