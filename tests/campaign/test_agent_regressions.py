"""What the 1000-scenario agent campaigns (campaigns/agent.yaml, filter on) found, kept as
exported failures and flown again as written on the real stack.

- 00700 (telemetry of vehicle 2 frozen 2.2 s, 6 % loss): the frozen agent kept announcing its
  last position on the swarm bus as new, so its neighbours' filters trusted a position its
  vehicle had left. An agent with stale own telemetry now stays silent and ages on the bus.
- 00978 (telemetry of vehicle 6 frozen 1.9 s): when the route ended, vehicle 6 was still
  closing on vehicle 7 at 2.5 m/s; the setpoint stream kept that velocity until PX4 took Hold
  and PX4's own braking, outside the filter, stopped it 2.9 m away. The agent now brakes to a
  stop under offboard before the end action.
- 00201 (iapf, agent 1 killed, 22 % loss) and 00225: that brake sent one zero setpoint and
  then waited; a brake longer than PX4's COM_OF_LOSS_T was an offboard loss, whose RTL climbed
  two vehicles stacked 3.3 m apart into each other (2.39 m; 00488 ended in that RTL). The
  brake now streams its zero setpoint every tick.
- 00495 (show_apf, 0.32 m GPS noise on every vehicle, 20 % loss): 2.97 m; each pair's margin
  was the sum of the two reported 1-std accuracies, 1.4 std of their relative error. It is now
  3 std of it (root sum of squares), never below the floor.
- 00200 (upload over 180 ms latency): a late re-request of item 2 was answered after PX4 had
  asked for item 3, and that copy reached PX4 after it stored the list ("No transfer": ERROR)
  while its ACCEPTED was lost. Stale requests are no longer answered, and an ERROR after every
  item went out is checked against the stored count.
- 00896 (20 % loss): 7 HEARTBEATs lost in a row after an ACCEPTED ARM ("armed not reached");
  a window without any HEARTBEAT no longer overrules PX4's ACCEPTED.

From the first run with every template and fault kind (wind and the mid-air stall on the
agent engine too; a partial run of 267 scenarios):
- 00146 and 00243 (gusts up to 6 m/s at take-off; 2.55 m and 1.58 m): the shared multicopter
  model let the wind its integrator had not learnt bypass the velocity loop, so a vehicle
  lifting off into wind was blown metres off at nearly the wind's speed, in PX4's take-off,
  outside the filter. Wind is a force now (drag, fought by the loop's proportional part).
- 00200 (vehicle 5 stalls at 14 m during the take-off of the others, 300 ms latency, gusts;
  1.29 m): the stalled mock vehicle flew a zero velocity and drifted with the gusts into a
  neighbour still climbing; a stalled vehicle now holds its point as PX4 would.
- 00227 (19 % loss): every HEARTBEAT for 6 s after PX4 ACCEPTED offboard was lost; the agent
  took the ACCEPTED, and its next tick read the old mode from the last HEARTBEAT as an
  operator's takeover. A mode seen only in a HEARTBEAT from before offboard was confirmed no
  longer counts.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from companion.campaign.runner import run_exported
from companion.mission.schema import Mission

DATA = Path(__file__).parent / "data"


@pytest.mark.parametrize(
    "name",
    [
        "agent_intrusion_00700",
        "agent_intrusion_00978",
        # the killed agent's last hold command gets no ACK: logged, on purpose
        pytest.param("agent_intrusion_00201", marks=pytest.mark.logged_errors),
        "agent_intrusion_00495",
        "agent_gust_intrusion_00146",
        "agent_gust_intrusion_00243",
        "agent_stall_intrusion_00200",
    ],
)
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


@pytest.mark.parametrize(
    "name", ["agent_incomplete_00200", "agent_incomplete_00896", "agent_gap_incomplete_00227"]
)
def test_exported_agent_incomplete_completes(name):
    path = DATA / f"{name}.yaml"
    doc = yaml.safe_load(path.read_text())
    assert doc["outcome"] == "incomplete"  # what it was when exported
    row = run_exported(path)
    assert row["error"] is None, row.get("traceback")
    assert row["collisions"] == 0 and row["warning_intrusions"] == 0
    assert row["agents_error"] == 0 and row["agents_failsafe"] == 0, row["agent_reasons"]
    assert row["outcome"] == "ok", row.get("agent_reasons")
