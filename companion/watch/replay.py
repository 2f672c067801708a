"""``--replay``: recorded .tlog files (the agents' ``--log-dir`` output) played into the view.

A .tlog is a sequence of (8-byte big-endian µs wall-clock stamp, one MAVLink packet); see
``companion.link.tlog``. Files are merged by stamp. A file that is cut short (a flight that
was killed mid-write) is replayed up to its last whole packet and the page says so; bytes
that do not decode are counted and named, never raised.

Seeking rebuilds the model from the start up to the wanted time: folding messages is cheap
(tens of thousands per second), and it keeps one code path for live and replayed data.
"""

from __future__ import annotations

import bisect
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from companion.dialect import mavlink

_STAMP = struct.Struct(">Q")
_V1, _V2 = 0xFE, 0xFD


class ReplayError(ValueError):
    """No replayable data: names the path and what is wrong."""


@dataclass
class TlogFile:
    path: Path
    messages: list[tuple[float, Any]] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)


def _packet_len(buf: bytes, i: int) -> int | None:
    """Length of the MAVLink packet starting at ``buf[i]``, None if it is not a packet start."""
    if i + 2 > len(buf):
        return None
    magic, n = buf[i], buf[i + 1]
    if magic == _V2:
        if i + 3 > len(buf):
            return None
        signed = buf[i + 2] & mavlink.MAVLINK_IFLAG_SIGNED
        return 12 + n + (13 if signed else 0)
    if magic == _V1:
        return 8 + n
    return None


def read_tlog(path: Path) -> TlogFile:
    """Every decodable message with its stamp (s); problems name byte offsets."""
    out = TlogFile(path)
    data = path.read_bytes()
    codec = mavlink.MAVLink(None)
    codec.robust_parsing = True
    i, bad = 0, 0
    while i < len(data):
        if i + 8 > len(data):
            out.problems.append(f"{path.name}: cut short: {len(data) - i} stray bytes at the end")
            break
        (stamp,) = _STAMP.unpack_from(data, i)
        n = _packet_len(data, i + 8)
        if n is None:
            out.problems.append(f"{path.name}: no MAVLink packet at byte {i + 8}; stopped there")
            break
        if i + 8 + n > len(data):
            out.problems.append(
                f"{path.name}: cut short at byte {i}: the last packet has "
                f"{len(data) - i - 8} of its {n} bytes; replaying the {len(out.messages)} before it"
            )
            break
        try:
            msgs = codec.parse_buffer(data[i + 8 : i + 8 + n]) or []
        except Exception:  # pymavlink can raise on pathological input
            msgs = []
        good = [m for m in msgs if not isinstance(m, mavlink.MAVLink_bad_data)]
        bad += len(good) == 0
        out.messages.extend((stamp * 1e-6, m) for m in good)
        i += 8 + n
    if bad:
        out.problems.append(f"{path.name}: {bad} packets did not decode (skipped)")
    return out


def find_tlogs(paths: list[Path]) -> list[Path]:
    files: list[Path] = []
    for p in paths:
        if p.is_dir():
            found = sorted(p.glob("*.tlog"))
            if not found:
                raise ReplayError(f"--replay {p}: no .tlog files in this directory")
            files.extend(found)
        elif p.is_file():
            files.append(p)
        else:
            raise ReplayError(f"--replay {p}: no such file or directory")
    return files


class Recording:
    """All messages of the given tlogs, merged and time-ordered (seconds from the first)."""

    def __init__(self, paths: list[Path]) -> None:
        self.files = [read_tlog(p) for p in find_tlogs(paths)]
        merged = sorted((m for f in self.files for m in f.messages), key=lambda x: x[0])
        if not merged:
            names = ", ".join(str(f.path) for f in self.files)
            raise ReplayError(f"--replay: no MAVLink messages in {names}")
        self.t0 = merged[0][0]
        self.times = [t - self.t0 for t, _ in merged]
        self.messages = [m for _, m in merged]
        self.problems = [p for f in self.files for p in f.problems]

    @property
    def duration(self) -> float:
        return self.times[-1]

    def index_at(self, t: float) -> int:
        """Number of messages with time <= t."""
        return bisect.bisect_right(self.times, t)


@dataclass
class Player:
    """Replay time: play/pause/speed/seek; ``advance(dt)`` moves it by wall time dt."""

    recording: Recording
    t: float = 0.0
    playing: bool = True
    speed: float = 1.0

    SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0)

    def advance(self, dt: float) -> None:
        if self.playing:
            self.t = min(self.recording.duration, self.t + dt * self.speed)
            if self.t >= self.recording.duration:
                self.playing = False

    def control(self, data: dict[str, Any]) -> None:
        """Apply one page control message; ValueError names what is wrong."""
        op = data.get("op")
        if op == "play":
            if self.t >= self.recording.duration:
                self.t = 0.0
            self.playing = True
        elif op == "pause":
            self.playing = False
        elif op == "speed":
            s = data.get("speed")
            if s not in self.SPEEDS:
                raise ValueError(f"speed must be one of {self.SPEEDS}, not {s!r}")
            self.speed = float(s)
        elif op == "seek":
            t = data.get("t")
            if isinstance(t, bool) or not isinstance(t, int | float) or not t == t:
                raise ValueError(f"seek needs a time in seconds, not {t!r}")
            self.t = max(0.0, min(float(t), self.recording.duration))
        else:
            raise ValueError(f"unknown replay control {op!r}; play, pause, speed or seek")

    def json(self) -> dict[str, Any]:
        return {"t": round(self.t, 2), "duration": round(self.recording.duration, 2),
                "playing": self.playing, "speed": self.speed}  # fmt: skip
