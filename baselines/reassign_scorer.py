"""The learned reassignment chooser: the teacher's score plus a learned linear correction.

`swarmzoo.baselines.learned_reassign.teacher_choice` picks the candidate point with the most
estimated unseen area per metre, ``log(unseen + 1e-3) - log(distance + 0.1)``, and on Explore
scans it where more than 85% of its surroundings is unseen. `ScoredChooser` keeps that score and
adds, per mission kind (Explore, Find Target), a weighted sum of the candidate's decision
features (`SCORE_FEATURES`, all from `swarmzoo.baselines.learned_reassign.decision_features`,
i.e. from what the GMP heard on the channel) and learns the weights and the Explore scan
threshold (`swarmzoo.training.reassign_cem`). All-zero weights and the 0.85 threshold are the
teacher exactly.

A checkpoint is a small JSON file (`save_scorer` / `load_scorer`): the weights, the threshold
and the command that trained them.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

#: The candidate fields the correction weighs, in parameter order. ``late_home`` is the
#: candidate's distance to its drone's home times the mission's elapsed-time fraction.
SCORE_FEATURES = (
    "mate_advantage",
    "density",
    "isolation",
    "home_distance",
    "flown",
    "distance",
    "unseen",
    "late_home",
)
MISSIONS = ("explore", "find_target")
#: Parameters per mission: one weight per feature; Explore adds the scan threshold.
N_WEIGHTS = len(SCORE_FEATURES)
TEACHER_SCAN_ABOVE = 0.85
FORMAT = "swarmzoo-reassign-scorer-1"


def n_params(mission: str) -> int:
    """Length of ``mission``'s parameter vector (weights, then the scan threshold on Explore)."""
    return N_WEIGHTS + (1 if mission == "explore" else 0)


def teacher_params(mission: str) -> np.ndarray:
    """The parameter vector that reproduces the teacher on ``mission``."""
    p = np.zeros(n_params(mission))
    if mission == "explore":
        p[-1] = TEACHER_SCAN_ABOVE
    return p


class ScoredChooser:
    """``chooser(features, mask) -> action`` for the reassignment station (`ReassignStation`).

    Args:
        params: ``{"explore": vector, "find_target": vector}`` (`n_params` long each); a
            missing mission uses the teacher's.
    """

    def __init__(self, params: dict[str, Any] | None = None) -> None:
        from swarmzoo.baselines.learned_reassign import CANDIDATE, DECISION, N_CANDIDATES

        self._cand, self._dec, self._k = CANDIDATE, DECISION, N_CANDIDATES
        self.params: dict[str, np.ndarray] = {}
        for m in MISSIONS:
            v = np.asarray((params or {}).get(m, teacher_params(m)), dtype=np.float64)
            if v.shape != (n_params(m),) or not np.all(np.isfinite(v)):
                raise ValueError(
                    f"reassign scorer: {m!r} needs {n_params(m)} finite parameters "
                    f"(weights of {list(SCORE_FEATURES)}"
                    + (" then the scan threshold" if m == "explore" else "")
                    + f"), got {np.asarray((params or {}).get(m)).tolist()}"
                )
            self.params[m] = v
        self._cols = [CANDIDATE.index(n) for n in SCORE_FEATURES if n != "late_home"]

    def __call__(self, f: np.ndarray, mask: np.ndarray) -> int:
        k, C = self._k, self._cand
        c = self._dec.get(f, "candidates").reshape(k, C.size).astype(np.float64)
        explore = f[self._dec.index("explore")] > 0.5
        p = self.params["explore" if explore else "find_target"]
        unseen, dist = c[:, C.index("unseen")], c[:, C.index("distance")]
        late = c[:, C.index("home_distance")] * float(f[self._dec.index("time")])
        phi = np.concatenate([c[:, self._cols], late[:, None]], axis=1)
        score = np.log(unseen + 1e-3) - np.log(dist + 0.1) + phi @ p[:N_WEIGHTS]
        score = np.where(mask[:k], score, -np.inf)
        r = int(np.argmax(score))
        scan_above = p[N_WEIGHTS] if explore else math.inf  # Find Target: always fly through
        return r if (unseen[r] > scan_above or not mask[r + k]) else r + k


def save_scorer(path: str | Path, params: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
    """Write a scorer checkpoint (``meta``: the training command, seeds, log)."""
    doc = {
        "format": FORMAT,
        "features": list(SCORE_FEATURES),
        "params": {m: [float(x) for x in params[m]] for m in MISSIONS},
        **meta,
    }
    Path(path).write_text(json.dumps(doc, indent=1) + "\n")


def load_scorer(path: str | Path) -> ScoredChooser:
    """The `ScoredChooser` of a checkpoint written by `save_scorer` (clear errors otherwise)."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"reassign scorer checkpoint not found: {p}")
    try:
        doc = json.loads(p.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"reassign scorer checkpoint {p} is not valid JSON: {e}") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ValueError(f"reassign scorer checkpoint {p}: expected format {FORMAT!r}")
    if doc.get("features") != list(SCORE_FEATURES):
        raise ValueError(
            f"reassign scorer checkpoint {p}: features {doc.get('features')} differ from "
            f"this version's {list(SCORE_FEATURES)}"
        )
    try:
        return ScoredChooser(doc["params"])
    except (KeyError, TypeError, ValueError) as e:
        raise ValueError(f"reassign scorer checkpoint {p}: {e}") from None
