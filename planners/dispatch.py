"""`DispatchGmp`: a GMP that hands out one mission point at a time (``learned_reassign``'s).

Steps 1-3 of the paper's GMP (sampling, k-means, mission points) are run exactly as for
``gmp_paper`` (same seed, so both fly the same points); steps 4-5 (fixed routes) are replaced by
dispatching: whenever a live drone has finished its current point, a chooser picks its next one
among the *free* points (not done and not claimed by a live drone) and the GMP sends the mission
``[Takeoff, Hover,] MoveToPoint(p) [, TurnInYaw(360°)]`` through the channel. The chooser also
decides whether to scan at the point or only fly through it.

* **Done points**: a point is *scanned* once its MoveToPoint and TurnInYaw are reported done,
  *flown* once a fly-through is done. Flown points leave the pool; when the pool is empty and the
  mission is not over (no detection, coverage goal not reached) they are re-opened once, now
  with a forced scan, so a fly-through never loses a point for good.
* **Completion** is read from the AMP's messages (kept through the GMP's `on_message` hook:
  the last task's `TaskCompleted`, or a `Heartbeat` saying the current mission is finished).
* **Lost drones** (failure event, crash or heartbeat timeout, as in the base GMP): the point a
  lost drone had claimed goes back to the pool; the survivors pick it up.
* **Seen-area estimate** (for the chooser's features): cells of a 1 m grid within 2 m of a
  reported drone position (its camera sweeps ahead while flying) or within 0.9 x the camera's
  detection range of a scanned point count as seen.
* **End**: a drone with nothing left lands (Explore) or flies home and lands (Find Target);
  `stop_search` (Explore, the estimate reached the coverage goal plus `STOP_MARGIN`) lands
  everyone; on a detection the base GMP's
  Find Target re-plan sends everyone home.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.spatial import cKDTree
from swarmzoo.envs.brief import MissionBrief
from swarmzoo.planners import messages as m
from swarmzoo.planners.gmp import GlobalMissionPlanner, GmpParams, Plan, plan_mission
from swarmzoo.planners.strategies import PaperStrategy
from swarmzoo.planners.tasks import (
    Hover,
    Land,
    Mission,
    MoveToPoint,
    ReturnHome,
    Takeoff,
    TurnInYaw,
)

_CELL_M, _FLY_R_M, _SCAN_R_FRAC = 1.0, 2.0, 0.9
#: Explore stops once the estimated coverage reaches the goal plus this (the estimate is coarse).
STOP_MARGIN = 0.0


class DispatchGmp(GlobalMissionPlanner):
    """A GMP that dispatches one mission point at a time (see the module docstring)."""

    def __init__(
        self, brief: MissionBrief, channel: Any, seed: int = 0, params: GmpParams | None = None
    ) -> None:
        params = params or GmpParams()
        full = plan_mission(brief, PaperStrategy(), np.random.default_rng(seed), params, seed)
        idle = {a: Mission(0, (Hover(0.0),)) for a in brief.agents}  # placeholder, never sent
        plan = Plan(
            full.samples,
            full.labels,
            full.mission_points,
            full.routes,
            idle,
            full.cpu_s,
            full.timings,
        )
        self._inbox: list[m.Message] = []  # what `step` received, for `_note_completions`
        super().__init__(
            brief, channel, seed=seed, params=params, replan_lost_agents=True, plan=plan
        )
        self.acked = {a: 0 for a in brief.agents}  # the placeholder needs no acknowledgement
        self.claims: dict[str, int | None] = {a: None for a in brief.agents}
        self.claim_scan: dict[str, bool] = {a: True for a in brief.agents}
        self.completed: dict[str, int] = {a: 0 for a in brief.agents}
        self.needs_takeoff: dict[str, bool] = {a: True for a in brief.agents}
        self.done: set[str] = set()
        self.scanned: set[int] = set()
        self.flown: set[int] = set()
        self.reopened = False
        self.search_over = False
        self.coverage = 0.0  # the GMP's own estimate (`estimated_coverage`), not the env's
        self.decisions = 0
        W, H = brief.zone_size
        xs, ys = np.arange(_CELL_M / 2, W, _CELL_M), np.arange(_CELL_M / 2, H, _CELL_M)
        self.cells = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
        self.seen = np.zeros(len(self.cells), dtype=bool)
        # Cells whose centre lies inside an obstacle are not free (a KD-tree query per obstacle:
        # no cells x obstacles matrix, which is 200 MB on the 256-drone preset).
        self.free_cells = np.ones(len(self.cells), dtype=bool)
        obs = brief.obstacles
        if len(obs):
            for idx in cKDTree(self.cells).query_ball_point(obs[:, :2], obs[:, 2]):
                self.free_cells[idx] = False
        self.scan_r = _SCAN_R_FRAC * brief.camera.detection_range_m

    # --- monitoring -------------------------------------------------------------------------
    def on_message(self, msg: m.Message, now: float) -> None:
        """Keep every received message: completions are read from them after the base `step`."""
        self._inbox.append(msg)

    def step(self, now: float) -> None:
        """The base GMP's message handling, then completions and the seen-area estimate."""
        super().step(now)
        inbox, self._inbox = self._inbox, []
        for msg in inbox:
            a = msg.src
            if a not in self.assigned or a in self.lost:
                continue
            cur = self.assigned[a]
            last_task = isinstance(msg, m.TaskCompleted) and msg.task_index == len(cur) - 1
            finished = isinstance(msg, m.Heartbeat) and msg.finished
            if (last_task or finished) and msg.mission_id == cur.mission_id:
                self._complete(a, cur.mission_id)
        for a in self.live():
            if not self.needs_takeoff[a]:
                self._mark(self.position[a], _FLY_R_M)

    def _complete(self, a: str, mission_id: int) -> None:
        if self.completed[a] >= mission_id:
            return
        self.completed[a] = mission_id
        pid = self.claims[a]
        if pid is not None:
            if self.claim_scan[a]:
                self.scanned.add(pid)
                self.flown.discard(pid)
                self._mark(self.plan.mission_points[pid], self.scan_r)
            else:
                self.flown.add(pid)
            self.claims[a] = None

    def _mark(self, xy: np.ndarray, r: float) -> None:
        self.seen |= np.sum((self.cells - xy) ** 2, axis=1) <= r * r

    def estimated_coverage(self) -> float:
        """Fraction of the free 1 m cells the GMP estimates seen (from its messages only)."""
        n = int(self.free_cells.sum())
        return float(np.count_nonzero(self.seen & self.free_cells)) / n if n else 0.0

    def unseen_near(self, xy: np.ndarray) -> float:
        """Fraction of grid cells within the scan radius of ``xy`` not yet (estimated) seen."""
        near = np.sum((self.cells - xy) ** 2, axis=1) <= self.scan_r**2
        n = int(near.sum())
        return float(np.sum(near & ~self.seen)) / n if n else 0.0

    def replan_lost_agent(self, agent: str, now: float, why: str = "") -> None:
        """A lost drone's claimed point goes back to the pool (the survivors pick it up)."""
        self.lost.add(agent)
        self.claims[agent] = None
        self.log(now, f"{agent} lost ({why}); its point is free again")

    # --- the pool ---------------------------------------------------------------------------
    def live(self) -> list[str]:
        return [a for a in self.brief.agents if a not in self.lost]

    def free_points(self) -> list[int]:
        """Points neither done nor claimed by a live drone (flown ones only once re-opened)."""
        taken = {c for a, c in self.claims.items() if c is not None and a not in self.lost}
        skip = self.scanned | taken | (set() if self.reopened else self.flown)
        return [i for i in range(len(self.plan.mission_points)) if i not in skip]

    def idle(self, a: str) -> bool:
        return self.claims[a] is None

    def pending(self, now: float) -> list[str]:
        """Drones that need a decision now; idle drones with nothing left are sent to land."""
        if self.target_estimate is not None or self.search_over:
            return []
        free = self.free_points()
        if not free and self.flown and not self.reopened:
            self.reopened = True
            self.log(now, f"pool empty: {len(self.flown)} flown-through points re-opened")
            free = self.free_points()
        out = []
        for a in self.live():
            if not self.idle(a):
                continue
            if free:
                out.append(a)
            elif a not in self.done:
                self._finish(a, now)
        return out

    def candidates(self, a: str, n: int) -> list[int]:
        """The ``n`` nearest free points of ``a`` (from its last reported position)."""
        free = self.free_points()
        if not free:
            return []
        d = np.hypot(*(self.plan.mission_points[free] - self.position[a]).T)
        return [free[i] for i in np.lexsort((np.asarray(free), d))[:n]]

    # --- missions ---------------------------------------------------------------------------
    def assign_point(self, a: str, pid: int, now: float, scan: bool = True) -> None:
        """Send ``a`` to point ``pid`` (claiming it), scanning there unless ``scan`` is False
        (re-opened points are always scanned)."""
        scan = bool(scan) or self.reopened
        p = self.plan.mission_points[pid]
        alt = self.brief.cruise_altitude_m
        tasks = [Takeoff(alt), Hover(self.params.hover_s)] if self.needs_takeoff[a] else []
        tasks.append(MoveToPoint((float(p[0]), float(p[1]), alt), int(pid)))
        if scan:
            tasks.append(TurnInYaw(2.0 * math.pi, self.params.scan_steps, self.params.scan_dwell_s))
        self.needs_takeoff[a] = False
        self.done.discard(a)
        self.claims[a], self.claim_scan[a] = int(pid), scan
        self.decisions += 1
        self._assign(a, tasks, now, monitor=True)

    def _finish(self, a: str, now: float) -> None:
        self.claims[a] = None
        self.done.add(a)
        b = self.brief
        if self.needs_takeoff[a]:
            tasks = [Hover(0.0)]  # never took off: stay landed
        elif b.mission == "find_target":
            tasks = [ReturnHome(tuple(b.takeoff_point(a)), b.cruise_altitude_m), Land()]
        else:
            tasks = [Land()]
        self.needs_takeoff[a] = True
        self._assign(a, tasks, now, monitor=False)

    def stop_search(self, now: float) -> None:
        """Explore: the team coverage reached the goal; every drone lands where it is."""
        self.search_over = True
        self.log(now, f"coverage {self.coverage:.3f} reached the goal: everyone lands")
        for a in self.live():
            if a not in self.done:
                self._finish(a, now)
