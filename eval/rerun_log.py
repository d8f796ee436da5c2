"""rerun-sdk recordings of an episode to a ``.rrd`` file (no viewer needed to write or check it).

`RerunRecorder` is an observer for `swarmzoo.eval.runner.run_episode`. It logs, on the
``sim_time`` timeline (simulated seconds):

* static: ``world/zone`` (boundary), ``world/obstacles`` (3D cylinders), ``world/takeoff``,
  ``world/target`` (Find Target), ``plan/mission_points``, ``plan/voronoi`` (the mission points'
  Voronoi cells clipped to the zone), ``plan/samples`` (sampled points, class id = k-means label);
* per step: ``world/drones`` (3D positions, one colour per drone), ``world/heading`` (arrows),
  ``world/camera/<agent>`` (the camera's view cone as line strips), ``world/trails/<agent>``
  (trajectory so far), ``metrics/coverage`` (scalar); every ``image_every_s``:
  ``world/coverage`` (the coverage grid as an RGB image: seen, unseen free, obstacle);
* ``events/env`` (env events of each agent) and ``events/planner`` (the GMP/AMP event log from
  ``policy.debug_state()["events"]``) as `rr.TextLog` lines.

Open the file with ``rerun file.rrd``. `read_entities` lists a recording's entity paths (used by
the tests) through ``rerun.chunk.RrdReader``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from swarmzoo.envs.events import events_of
from swarmzoo.eval.metrics import EpisodeRecord

OBSTACLE_HEIGHT_M = 3.0
TIMELINE = "sim_time"


def _rr() -> Any:
    try:
        import rerun as rr
    except ImportError as exc:  # pragma: no cover - depends on the optional extra
        raise ImportError(
            "rerun recordings need the 'viz' extra: pip install 'swarmzoo[viz]'"
        ) from exc
    return rr


def _rgb(colors: list[tuple[float, ...]]) -> np.ndarray:
    return (np.asarray(colors)[:, :3] * 255).astype(np.uint8)


def camera_cone(pos: np.ndarray, yaw: float, hfov: float, rng: float, n_arc: int = 9) -> list:
    """Line strips of a horizontal view cone: apex -> arc -> apex, at the drone's altitude."""
    angles = yaw + np.linspace(-hfov / 2.0, hfov / 2.0, n_arc)
    arc = np.column_stack(
        [pos[0] + rng * np.cos(angles), pos[1] + rng * np.sin(angles), np.full(n_arc, pos[2])]
    )
    apex = np.asarray(pos, dtype=np.float64)[None, :]
    return [np.vstack([apex, arc, apex])]


def coverage_image(coverage: np.ndarray, free_mask: np.ndarray) -> np.ndarray:
    """``(ny, nx, 3)`` uint8, row 0 = top (largest y): seen green, free grey, obstacle black."""
    img = np.zeros(coverage.shape + (3,), dtype=np.uint8)
    img[free_mask] = (90, 90, 90)
    img[coverage & free_mask] = (60, 200, 90)
    return img[::-1]


class RerunRecorder:
    """Observer that writes one episode to ``path`` (``.rrd``)."""

    def __init__(
        self,
        path: str | Path,
        *,
        application_id: str = "swarmzoo",
        image_every_s: float = 1.0,
        trail_every: int = 5,
    ) -> None:
        self.path = Path(path)
        self.image_every_s = float(image_every_s)
        self.trail_every = max(1, int(trail_every))
        self.application_id = application_id
        self.rec: Any = None
        self._planner_events_seen = 0

    # ---- observer hooks ---------------------------------------------------------------------

    def on_reset(self, env: Any, policy: Any) -> None:
        rr = _rr()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        base = env.unwrapped
        brief = base.brief
        self.rec = rec = rr.RecordingStream(
            self.application_id, recording_id=f"{brief.mission}-{id(self):x}"
        )
        rec.save(str(self.path))
        snap = base.snapshot()
        self._agents = list(snap["agents"])
        from swarmzoo.eval.plots import drone_colors, voronoi_cells

        self._colors = _rgb(drone_colors(len(self._agents)))
        self._hfov = float(snap["camera_hfov"])
        self._range = float(snap["camera_range"])
        self._trails: list[list[np.ndarray]] = [[] for _ in self._agents]
        self._step = 0
        self._last_image_t = -math.inf
        w, h = snap["zone_size"]
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.log(
            "world/zone",
            rr.LineStrips3D(
                [[[0, 0, 0], [w, 0, 0], [w, h, 0], [0, h, 0], [0, 0, 0]]], colors=[(200, 200, 200)]
            ),
            static=True,
        )
        obs = np.asarray(snap["obstacles"], dtype=np.float64).reshape(-1, 3)
        if len(obs):
            rec.log(
                "world/obstacles",
                rr.Cylinders3D(
                    lengths=np.full(len(obs), OBSTACLE_HEIGHT_M),
                    radii=obs[:, 2],
                    centers=np.column_stack([obs[:, :2], np.full(len(obs), OBSTACLE_HEIGHT_M / 2)]),
                    colors=[(110, 110, 110)],
                ),
                static=True,
            )
        tk = np.asarray(snap["takeoff_points"], dtype=np.float64).reshape(-1, 2)
        rec.log(
            "world/takeoff",
            rr.Points3D(
                np.column_stack([tk, np.zeros(len(tk))]),
                colors=self._colors,
                radii=0.15,
                labels=self._agents,
            ),
            static=True,
        )
        if snap.get("target") is not None:
            rec.log(
                "world/target",
                rr.Points3D([snap["target"]], colors=[(255, 200, 0)], radii=0.2, labels=["target"]),
                static=True,
            )
        plan = _debug_state(policy)
        alt = float(brief.cruise_altitude_m)
        mp = np.asarray(plan.get("mission_points", np.zeros((0, 2))), dtype=float).reshape(-1, 2)
        if len(mp):
            rec.log(
                "plan/mission_points",
                rr.Points3D(
                    np.column_stack([mp, np.full(len(mp), alt)]),
                    radii=0.12,
                    colors=self._route_colors(plan, len(mp)),
                ),
                static=True,
            )
            cells = [c for c in voronoi_cells(mp, (w, h)) if len(c)]
            if cells:
                rec.log(
                    "plan/voronoi",
                    rr.LineStrips3D(
                        [np.column_stack([c, np.zeros(len(c))]) for c in cells],
                        colors=[(170, 170, 170)],
                        radii=0.02,
                    ),
                    static=True,
                )
        samples = np.asarray(plan.get("samples", np.zeros((0, 2))), dtype=float).reshape(-1, 2)
        labels = np.asarray(plan.get("labels", np.zeros(0)), dtype=np.int64).ravel()
        if len(samples) and len(labels) == len(samples):
            rec.log(
                "plan/samples",
                rr.Points3D(
                    np.column_stack([samples, np.zeros(len(samples))]), class_ids=labels, radii=0.04
                ),
                static=True,
            )
        self._free = np.asarray(snap["free_mask"], dtype=bool)
        rec.set_time(TIMELINE, duration=0.0)
        self._log_state(snap)
        self._log_planner_events(plan)

    def on_step(self, env: Any, policy: Any, infos: dict[str, Any]) -> None:
        rr = _rr()
        rec = self.rec
        self._step += 1
        snap = env.unwrapped.snapshot()
        t = float(snap["time_s"])
        rec.set_time(TIMELINE, duration=t)
        self._log_state(snap)
        for agent, info in infos.items():
            for ev in events_of(info):
                rec.log("events/env", rr.TextLog(f"{agent}: {ev}", level="INFO"))
        self._log_planner_events(_debug_state(policy))

    def on_end(self, env: Any, policy: Any, record: EpisodeRecord) -> None:
        rr = _rr()
        rec = self.rec
        snap = env.unwrapped.snapshot()
        rec.set_time(TIMELINE, duration=float(snap["time_s"]))
        self._log_state(snap, force_image=True)
        t = "n/a" if math.isnan(record.mission_time_s) else f"{record.mission_time_s:.1f} s"
        rec.log(
            "events/env",
            rr.TextLog(
                f"end: success={record.success} mission_time={t} coverage={record.coverage:.3f}",
                level="INFO",
            ),
        )
        rec.flush()
        rec.disconnect()

    # ---- helpers ----------------------------------------------------------------------------

    def _route_colors(self, plan: dict[str, Any], k: int) -> np.ndarray:
        out = np.full((k, 3), 30, dtype=np.uint8)
        for i, r in enumerate((plan.get("routes") or [])[: len(self._colors)]):
            out[np.asarray(r, dtype=np.intp)] = self._colors[i]
        return out

    def _log_state(self, snap: dict[str, Any], force_image: bool = False) -> None:
        rr = _rr()
        rec = self.rec
        pos = np.asarray(snap["positions"], dtype=np.float64)
        yaw = np.asarray(snap["yaws"], dtype=np.float64)
        rec.log(
            "world/drones", rr.Points3D(pos, colors=self._colors, radii=0.25, labels=self._agents)
        )
        heading = np.column_stack([np.cos(yaw), np.sin(yaw), np.zeros(len(yaw))]) * 0.6
        rec.log("world/heading", rr.Arrows3D(origins=pos, vectors=heading, colors=self._colors))
        states = snap["flight_states"]
        for i, a in enumerate(self._agents):
            self._trails[i].append(pos[i])
            if states[i] == "flying":
                rec.log(
                    f"world/camera/{a}",
                    rr.LineStrips3D(
                        camera_cone(pos[i], yaw[i], self._hfov, self._range),
                        colors=[self._colors[i]],
                        radii=0.01,
                    ),
                )
            else:
                rec.log(f"world/camera/{a}", rr.Clear(recursive=False))
            if self._step % self.trail_every == 0 or force_image:
                rec.log(
                    f"world/trails/{a}",
                    rr.LineStrips3D(
                        [np.asarray(self._trails[i])], colors=[self._colors[i]], radii=0.03
                    ),
                )
        cov = np.asarray(snap["coverage"], dtype=bool)
        rec.log("metrics/coverage", rr.Scalars(float(cov.sum()) / max(int(self._free.sum()), 1)))
        t = float(snap["time_s"])
        if force_image or t - self._last_image_t >= self.image_every_s - 1e-9:
            self._last_image_t = t
            rec.log("world/coverage", rr.Image(coverage_image(cov, self._free)))

    def _log_planner_events(self, plan: dict[str, Any]) -> None:
        rr = _rr()
        events = plan.get("events") or []
        for ev in events[self._planner_events_seen :]:
            text = ev[1] if isinstance(ev, (tuple, list)) and len(ev) > 1 else str(ev)
            self.rec.log("events/planner", rr.TextLog(str(text), level="DEBUG"))
        self._planner_events_seen = max(self._planner_events_seen, len(events))


def _debug_state(policy: Any) -> dict[str, Any]:
    from swarmzoo.eval.plots import _debug_state as ds

    return ds(policy)


def read_entities(path: str | Path) -> dict[str, int]:
    """``{entity path: rows}`` of the first recording in an ``.rrd`` file (no viewer)."""
    import rerun.chunk as rrc

    store = rrc.RrdReader(str(path)).store()
    rows: dict[str, int] = {}
    for chunk in store.stream():
        rows[chunk.entity_path] = rows.get(chunk.entity_path, 0) + int(chunk.num_rows)
    return rows


def read_text_log(path: str | Path, entity: str = "/events/planner") -> list[str]:
    """The `rr.TextLog` lines logged to ``entity`` in an ``.rrd`` file, in file order."""
    import rerun.chunk as rrc

    store = rrc.RrdReader(str(path)).store()
    out: list[str] = []
    for chunk in store.stream():
        if chunk.entity_path != entity:
            continue
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            if name.endswith("TextLog:text"):
                for v in batch.column(name).to_pylist():
                    out.extend(v if isinstance(v, list) else [v])
    return [str(x) for x in out if x is not None]
