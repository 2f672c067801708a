"""Helpers for the end-to-end tests: real processes started the way a user starts them."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from sitl_mock.testing import fleet_ports
from tests.agent.ports import fleet_block

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent  # this venv's console scripts (companion, sitl-mock)
QUICK_LINE = ROOT / "tests" / "agent" / "quick_line.yaml"
# PX4 parameters that shorten take-off and landing (same logic, quicker phases)
FAST_PHASES = {"MPC_TKO_SPEED": 3.0, "MPC_LAND_SPEED": 2.5, "COM_DISARM_LAND": 0.5}


def env() -> dict[str, str]:
    return {**os.environ, "PYTHONUNBUFFERED": "1"}


def assert_clean_output(text: str, who: str) -> None:
    """A real process's output carries no swallowed exception (the in-process check's twin)."""
    assert "Traceback" not in text, f"{who} printed a traceback:\n{text[-3000:]}"
    bad = [ln for ln in text.splitlines() if " ERROR " in ln or ln.startswith("ERROR")]
    assert not bad, f"{who} logged errors:\n" + "\n".join(bad[:10])


@dataclass
class MockProcess:
    proc: subprocess.Popen
    ports: dict[str, int]
    n: int
    head: str = ""  # what it printed while starting

    def wait_started(self) -> None:
        """Until it printed its n port lines (once every socket is bound), so a test's reply
        windows never include the start-up (imports on a loaded machine)."""
        assert self.proc.stdout is not None
        while self.head.count(" sysid ") < self.n:
            line = self.proc.stdout.readline()  # pytest-timeout bounds a mock that hangs
            assert line, f"sitl-mock exited while starting:\n{self.head}{self.output()}"
            self.head += line

    def output(self) -> str:
        """Stop the process (if still running) and return everything it printed."""
        if self.proc.poll() is None:
            self.proc.terminate()
        try:
            out, _ = self.proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, _ = self.proc.communicate()
        return self.head + out


@contextlib.contextmanager
def sitl_mock(n: int, *flags: str, duration: float = 30.0) -> Iterator[MockProcess]:
    """``sitl-mock`` as its own process on a free port block; output checked on exit."""
    ports = fleet_ports(n, fleet_block(n))
    cmd = [
        str(BIN / "sitl-mock"), "--vehicles", str(n),
        "--offboard-peer-base", str(ports["offboard_peer_base"]),
        "--offboard-bind-base", str(ports["offboard_bind_base"]),
        "--gcs-bind-base", str(ports["gcs_bind_base"]),
        "--gcs-peer-port", str(ports["gcs_peer_port"]),
        "--duration", str(duration), "--seed", "3", *flags,
    ]  # fmt: skip
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env()
    )
    mp = MockProcess(proc, ports, n)
    ok = False
    try:
        mp.wait_started()
        yield mp
        ok = True
    finally:
        text = mp.output()
        if ok:
            assert_clean_output(text, "sitl-mock")
