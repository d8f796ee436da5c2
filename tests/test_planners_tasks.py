"""Task lists per mission kind and the Find Target re-plan (finder and the others)."""

import math

import numpy as np
import pytest
from swarmzoo.planners.gmp import (
    GmpParams,
    find_target_replan_tasks,
    generate_mission,
    generate_tasks,
)
from swarmzoo.planners.tasks import (
    Hover,
    Inspect,
    Land,
    Mission,
    MoveToPoint,
    ReturnHome,
    Show,
    Takeoff,
    TurnInYaw,
)

ROUTE = np.array([[2.0, 3.0], [4.0, 6.0]])


@pytest.mark.parametrize("kind", ["explore", "find_target"])
def test_task_list_per_mission_kind(kind, make_brief):
    b = make_brief(kind)
    tasks = generate_tasks(ROUTE, [7, 3], b, GmpParams(hover_s=0.5, scan_steps=4))
    kinds = [type(t) for t in tasks]
    # Takeoff, Hover, [MoveToPoint, TurnInYaw]*, Land: the paper's mission, both kinds.
    assert kinds == [Takeoff, Hover, MoveToPoint, TurnInYaw, MoveToPoint, TurnInYaw, Land]
    assert tasks[0].altitude_m == 1.3 and tasks[1].duration_s == 0.5
    assert tasks[2].point == (2.0, 3.0, 1.3) and tasks[2].point_id == 7
    assert tasks[4].point == (4.0, 6.0, 1.3) and tasks[4].point_id == 3
    assert tasks[3].angle_rad == pytest.approx(2 * math.pi) and tasks[3].steps == 4
    m = generate_mission(0, tasks, b)
    assert m.point_ids() == [7, 3]
    # Only Find Target missions monitor the target event (the AMP does not know the kind).
    assert m.monitor_events == (
        frozenset({"target_detected"}) if kind == "find_target" else frozenset()
    )


def test_scanless_tasks_for_sweeps(make_brief):
    tasks = generate_tasks(ROUTE, [0, 1], make_brief(), scan=False, takeoff=False)
    assert [type(t) for t in tasks] == [MoveToPoint, MoveToPoint, Land]


def test_replan_finder_shows_inspects_returns_lands(make_brief):
    b = make_brief("find_target")
    tasks = find_target_replan_tasks(True, (2.0, 7.0, 1.3), (1.0, 0.5), b, GmpParams(inspect_s=2.5))
    assert [type(t) for t in tasks] == [Show, Inspect, ReturnHome, Land]
    assert tasks[1].target == (2.0, 7.0, 1.3) and tasks[1].duration_s == 2.5
    assert tasks[2].home == (1.0, 0.5) and tasks[2].altitude_m == 1.3
    assert not generate_mission(5, tasks, b, monitor=False).monitor_events


def test_replan_others_return_home_and_land(make_brief):
    b = make_brief("find_target")
    tasks = find_target_replan_tasks(False, (2.0, 7.0, 1.3), (8.0, 0.5), b)
    # Takeoff first: an agent that already landed at its last point must climb again.
    assert [type(t) for t in tasks] == [Takeoff, ReturnHome, Land]
    assert tasks[1].home == (8.0, 0.5)


@pytest.mark.parametrize(
    "bad",
    [
        lambda: Takeoff(0.0),
        lambda: Hover(-1.0),
        lambda: MoveToPoint((1.0, 2.0)),
        lambda: MoveToPoint((1.0, float("nan"), 1.0)),
        lambda: TurnInYaw(steps=0),
        lambda: Inspect((0, 0, 0), -1.0),
        lambda: Show(height_m=0.0),
        lambda: ReturnHome((1, 2, 3), 1.0),
    ],
)
def test_invalid_tasks_raise(bad):
    with pytest.raises(ValueError):
        bad()


def test_mission_validates_tasks_and_events():
    with pytest.raises(TypeError):
        Mission(0, (Takeoff(1.0), "fly"))
    with pytest.raises(ValueError):
        Mission(0, (Land(),), frozenset({"explode"}))
    m = Mission(3, [Takeoff(1.0), Land()])
    assert isinstance(m.tasks, tuple) and len(m) == 2
