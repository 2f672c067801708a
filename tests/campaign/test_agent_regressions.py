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

From the full run of that SPEC (6e08ce2):
- 00961 (head-on swap, vehicle 5's agent killed at 22.8 s; 1.28 m at 48 s): PX4's offboard
  loss took its default action, RTL, and the vehicle flew home and descended through the
  crossing rows, unseen on the swarm bus. The agent now sets COM_OBL_RC_ACT before arming from
  the mission's safety.offboard_loss_action (default hold: the vehicle stays where the others
  last saw it), and a neighbour unheard for longer than the law's forget time stays in the
  filter.
- 00851 (27 % loss, then vehicle 6 silent for 3.4 s): no echo for PARAM_SET MIS_TAKEOFF_ALT in
  11 tries (5 sets reached the mock, all 5 echoes were lost). Parameter requests try 21 times
  now, and a window in which the vehicle sent nothing at all is not counted as a try.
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
        # vehicle 5 stalls in its own take-off: its agent reports "takeoff not reached"
        pytest.param("agent_stall_intrusion_00200", marks=pytest.mark.logged_errors),
        # the killed agent's last hold command gets no ACK: logged, on purpose
        pytest.param("agent_killed_intrusion_00961", marks=pytest.mark.logged_errors),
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
    "name",
    [
        "agent_incomplete_00200",
        "agent_incomplete_00896",
        "agent_gap_incomplete_00227",
        "agent_silent_incomplete_00851",
    ],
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
