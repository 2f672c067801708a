"""sitl-mock's command line: negative start coordinates need no '=' form; the event loop is
chosen explicitly (auto: uvloop when installed, logged)."""

from __future__ import annotations

from sitl_mock.cli import _join_negative_values, build_parser


def test_negative_start_positions_parse():
    argv = ["-n", "2", "--start", "-6,6", "--start", "0,-3,-10", "--home", "-33.9,151.2,20"]
    args = build_parser().parse_args(_join_negative_values(argv))
    assert args.start == ["-6,6", "0,-3,-10"]
    assert args.home == "-33.9,151.2,20"
    assert args.vehicles == 2


def test_event_loop_choice_is_explicit(monkeypatch):
    import importlib.util

    import pytest

    from sitl_mock import cli

    assert build_parser().parse_args([]).loop == "auto"
    assert cli.choose_loop("asyncio") == "asyncio"
    have = importlib.util.find_spec("uvloop") is not None
    assert cli.choose_loop("auto") == ("uvloop" if have else "asyncio")
    monkeypatch.setattr(importlib.util, "find_spec", lambda name: None)  # uvloop not installed
    assert cli.choose_loop("auto") == "asyncio"
    with pytest.raises(cli.LoopUnavailable, match="uvloop is not installed"):
        cli.choose_loop("uvloop")
    assert cli.main(["--loop", "uvloop"]) == 2  # a clear error, not a silent fallback


def test_wind_and_stall_flags_reach_the_vehicles():
    """--wind and --stall-at become the faulted vehicles' own state (index 1 only here); the
    stall time counts from the fleet's start, as every other scheduled fault does."""
    import pytest

    from sitl_mock.cli import config_from_args
    from sitl_mock.fleet import MockFleet
    from sitl_mock.testing import VehicleHarness

    argv = ["-n", "2", "--wind", "1.5,-2", "--stall-at", "30", "--fault-vehicles", "1"]
    cfg = config_from_args(build_parser().parse_args(_join_negative_values(argv)))
    faults = cfg.faults
    assert isinstance(faults, dict) and set(faults) == {1}
    fleet = MockFleet(cfg)
    fleet.started_at = 100.0
    v = VehicleHarness().v
    fleet._apply_vehicle_faults(v, faults[1])
    assert v.state.wind == (1.5, -2.0, 0.0) and v.state.stall_at == 130.0
    with pytest.raises(SystemExit, match="--wind"):
        config_from_args(build_parser().parse_args(["--wind", "1,2,3"]))
