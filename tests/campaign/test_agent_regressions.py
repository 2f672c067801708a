"""The two pairs the 1000-scenario agent campaign (campaigns/agent.yaml, filter on) found
inside keep-out, kept as exported failures and flown again as written on the real stack.

- 00700 (telemetry of vehicle 2 frozen 2.2 s, 6 % loss): the frozen agent kept announcing its
  last position on the swarm bus as new, so its neighbours' filters trusted a position its
  vehicle had left. An agent with stale own telemetry now stays silent and ages on the bus.
- 00978 (telemetry of vehicle 6 frozen 1.9 s): when the route ended, vehicle 6 was still
  closing on vehicle 7 at 2.5 m/s; the setpoint stream kept that velocity until PX4 took Hold
  and PX4's own braking, outside the filter, stopped it 2.9 m away. The agent now brakes to a
  stop under offboard before the end action.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from companion.campaign.runner import run_exported
from companion.mission.schema import Mission

DATA = Path(__file__).parent / "data"


@pytest.mark.parametrize("name", ["agent_intrusion_00700", "agent_intrusion_00978"])
def test_exported_agent_intrusion_keeps_out(name):
    path = DATA / f"{name}.yaml"
    doc = yaml.safe_load(path.read_text())
    assert doc["outcome"] == "warning_intrusion"  # what it was when exported
    keep_out = Mission.model_validate(doc["mission"]).safety.warning_radius
    assert doc["min_separation_m"] < keep_out
    row = run_exported(path)
    assert row["error"] is None, row.get("traceback")
    assert row["collisions"] == 0 and row["warning_intrusions"] == 0
    assert row["min_separation_m"] >= keep_out, row
    assert row["outcome"] == "ok", row.get("agent_reasons")
