"""sitl-mock's command line: negative start coordinates need no '=' form."""

from __future__ import annotations

from sitl_mock.cli import _join_negative_values, build_parser


def test_negative_start_positions_parse():
    argv = ["-n", "2", "--start", "-6,6", "--start", "0,-3,-10", "--home", "-33.9,151.2,20"]
    args = build_parser().parse_args(_join_negative_values(argv))
    assert args.start == ["-6,6", "0,-3,-10"]
    assert args.home == "-33.9,151.2,20"
    assert args.vehicles == 2
