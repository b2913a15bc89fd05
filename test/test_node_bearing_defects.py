"""Live bearing-defect injection across processes, as test_node_faults.py does for a tooth
fault: an outer-race defect set on the running rig (rclpy parameter services, from a separate
real rclpy node) is an event on ``~/events`` and in the recording, and from it on the housing
accelerometer rings at the impacts (docs/faults.md "Bearing defects")."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from rig_helpers import HAVE_RCLPY, change_live

from gear_rig_sim.recording.dataset import load

pytestmark = [
    pytest.mark.integration,
    pytest.mark.skipif(not HAVE_RCLPY, reason="the ROS 2 Jazzy wheels are not installed"),
]
#: Simulated seconds of healthy running before the defect is set, and after it.
HEALTHY, DEFECTIVE = 0.1, 0.1


@pytest.fixture(scope="module")
def injected(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    from rclpy.parameter import Parameter

    change = [Parameter("bearing_defect.type", Parameter.Type.STRING, "outer"),
              Parameter("bearing_defect.size", Parameter.Type.DOUBLE, 2e-3)]
    def settled(r: Any) -> bool:  # DEFECTIVE s simulated after the change, however late it was made
        return bool(r.events) and r.sim_time() >= r.events[0][1][0].time + DEFECTIVE

    return change_live(tmp_path_factory.mktemp("bearing"), change, ("signals", "events"), HEALTHY, settled)


def test_the_defect_is_an_event_and_the_housing_rings_from_it_on(injected: dict[str, Any]) -> None:
    assert injected["answers"].result.successful, injected["answers"].result.reason
    assert injected["status"] == 0, injected["log"]
    published = [e for _, events in injected["received"].events for e in events]
    assert [(e.parameter, e.before, e.after, e.cause) for e in published] == [
        ("bearing_defect.type", "none", "outer", "parameter"), ("bearing_defect.size", "0.001", "0.002", "parameter")]
    ds = load(injected["recording"])
    assert ds.events == published
    t_event = ds.events[0].time
    t, housing = ds["t"], ds["accel_housing_y"]
    before = housing[(t < t_event) & (t >= t_event - HEALTHY / 2)]
    after = housing[(t >= t_event + 0.01) & (t < t_event + DEFECTIVE)]
    assert before.size > 1000 and after.size > 1000
    assert np.std(after) > 2.0 * np.std(before)  # the impacts excite the housing's mode
