"""Manual conformance check with MAVProxy (not part of `make test`: MAVProxy is not a
project dependency). Install it into .venv first (`.venv/bin/pip install MAVProxy`), then

    .venv/bin/python -m tests.conformance.mavproxy_check [--base 31980]

Starts `sitl-mock` (one vehicle) on a loopback port block, drives MAVProxy through its
stdin with a short script, and checks MAVProxy's own output line by line. Every process is
bounded by a timeout and stopped at the end. Exit status 0 when every check passed.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

MISSION = (
    "QGC WPL 110\n"
    "0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488\t1\n"
    "1\t0\t3\t22\t0\t0\t0\t0\t47.397742\t8.545594\t5\t1\n"
    "2\t0\t3\t16\t0\t2\t0\t0\t47.397800\t8.545600\t5\t1\n"
)

# (seconds to wait before, command). MAVProxy 1.8.75's `mode NAME` fails on PX4
# (it passes px4_map's tuple to set_mode: "required argument is not a float"), so modes
# are set with `long DO_SET_MODE 129 main sub`, which is what its mode command would send.
SCRIPT = [
    (6.0, "param show COM_OF_LOSS_T"),
    (0.0, "param show COM_OBL_RC_ACT"),
    (0.0, "param set NAV_DLL_ACT 2"),
    (1.0, "param show NAV_DLL_ACT"),
    (0.0, "long DO_SET_MODE 129 4 5"),
    (2.5, "long DO_SET_MODE 129 4 3"),
    (1.5, "arm throttle"),
    (1.5, "long DO_SET_MODE 129 6 0"),
    (1.5, "disarm"),
    (1.0, "wp load {mission}"),
    (2.0, "wp list"),
    (2.0, "exit"),
]

CHECKS = [
    ("sees the vehicle (sysid 1, compid 1)", "Detected vehicle 1:1"),
    ("HEARTBEAT decodes to PX4 Hold (LOITER)", "Mode LOITER"),
    ("full parameter download completes", "Received "),
    ("COM_OF_LOSS_T float default 1.0", "COM_OF_LOSS_T    1.0"),
    ("COM_OBL_RC_ACT int default 0", "COM_OBL_RC_ACT   0"),
    ("int param set and echoed", "NAV_DLL_ACT      2"),
    ("DO_SET_MODE RTL accepted, mode shows RTL", "Mode RTL"),
    ("arm accepted", "COMPONENT_ARM_DISARM: ACCEPTED"),
    ("ARMED shown", "ARMED"),
    ("OFFBOARD without setpoints while armed: verdict ACK", "DO_SET_MODE: TEMPORARILY_REJECTED"),
    ("STATUSTEXT shown with PX4 text", "AP: Armed by external command"),
    ("mission upload accepted", "Got MISSION_ACK: TYPE_MISSION: ACCEPTED"),
    ("mission download lists 3 items", "Requesting 3 waypoints"),
]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--base",
        type=int,
        default=31980,
        help="first UDP port of a 4-port block (outside the tests' 20000-29999)",
    )
    args = ap.parse_args(argv)
    mavproxy = shutil.which("mavproxy.py", path=str(Path(sys.executable).parent))
    if mavproxy is None:
        print("mavproxy.py not found next to this Python; pip install MAVProxy first")
        return 2
    b = args.base
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    with tempfile.TemporaryDirectory() as tmp:
        mission = Path(tmp) / "mission.txt"
        mission.write_text(MISSION)
        mock = subprocess.Popen(
            [sys.executable, "-m", "sitl_mock.cli", "--vehicles", "1",
             "--offboard-peer-base", str(b), "--offboard-bind-base", str(b + 1),
             "--gcs-bind-base", str(b + 2), "--gcs-peer-port", str(b + 3),
             "--bind-host", "127.0.0.1", "--duration", "60"],
            cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        proxy = subprocess.Popen(
            [mavproxy, f"--master=udpin:127.0.0.1:{b + 3}", "--no-state"],
            cwd=tmp, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT, text=True,
        )  # fmt: skip
        try:
            assert proxy.stdin is not None
            for delay, cmd in SCRIPT:
                time.sleep(delay)
                proxy.stdin.write(cmd.format(mission=mission) + "\n")
                proxy.stdin.flush()
            out, _ = proxy.communicate(timeout=15)
        except (subprocess.TimeoutExpired, BrokenPipeError):
            proxy.kill()
            out, _ = proxy.communicate(timeout=5)
        finally:
            mock.terminate()
            try:
                mock.wait(timeout=5)
            except subprocess.TimeoutExpired:
                mock.kill()
    failed = 0
    for what, needle in CHECKS:
        ok = needle in out
        failed += not ok
        print(f"{'PASS' if ok else 'FAIL'}  {what}")
    if failed:
        print("--- MAVProxy output ---\n" + out)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
