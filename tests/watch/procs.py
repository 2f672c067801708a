"""Real processes as a user starts them: ``companion fly`` / ``companion watch``."""

from __future__ import annotations

import asyncio
import contextlib
import os
import re
import signal
import sys
from dataclasses import dataclass, field
from pathlib import Path

from tests.agent.ports import Ports

ROOT = Path(__file__).resolve().parents[2]
URL = re.compile(r"watch: open (http://\S+)")
FAST_LANDING = ["--param", "MPC_LAND_SPEED=1.5", "--param", "COM_DISARM_LAND=1.0"]


def fly_args(mission: Path, p: Ports, *extra: str) -> list[str]:
    return [
        "fly", str(mission), "--connect-base", str(p.connect), "--fleet-bind-base", str(p.fleet),
        "--gcs-bind-base", str(p.gcs), "--swarm-base", str(p.swarm),
        "--gcs-peer-port", str(p.gcs_peer), *FAST_LANDING, *extra,
    ]  # fmt: skip


@dataclass
class Proc:
    proc: asyncio.subprocess.Process
    lines: list[str] = field(default_factory=list)
    _reader: asyncio.Task[None] | None = None

    @classmethod
    async def start(cls, *args: str) -> Proc:
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        proc = await asyncio.create_subprocess_exec(
            sys.executable, "-m", "companion.cli", *args, cwd=ROOT, env=env,
            stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.STDOUT,
        )  # fmt: skip
        self = cls(proc)
        self._reader = asyncio.get_running_loop().create_task(self._read())
        return self

    async def _read(self) -> None:
        assert self.proc.stdout is not None
        while line := await self.proc.stdout.readline():
            self.lines.append(line.decode(errors="replace").rstrip())

    async def wait_line(self, pattern: str | re.Pattern[str], timeout_s: float = 30.0) -> re.Match:
        rx = re.compile(pattern) if isinstance(pattern, str) else pattern
        loop = asyncio.get_running_loop()
        end = loop.time() + timeout_s
        while loop.time() < end:
            for line in self.lines:
                if m := rx.search(line):
                    return m
            if self.proc.returncode is not None:
                break
            await asyncio.sleep(0.1)
        raise AssertionError(f"no line matching {rx.pattern!r}; output:\n" + "\n".join(self.lines))

    async def url(self) -> str:
        return (await self.wait_line(URL)).group(1)

    async def stop(self, sig: int = signal.SIGINT, timeout_s: float = 20.0) -> int:
        if self.proc.returncode is None:
            with contextlib.suppress(ProcessLookupError):
                self.proc.send_signal(sig)
        try:
            rc = await asyncio.wait_for(self.proc.wait(), timeout_s)
        except TimeoutError:
            self.proc.kill()
            rc = await self.proc.wait()
        if self._reader is not None:
            with contextlib.suppress(Exception):
                await asyncio.wait_for(self._reader, 5)
        return rc

    @property
    def output(self) -> str:
        return "\n".join(self.lines)
