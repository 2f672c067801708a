"""The broken-mission corpus: each file gives its own specific error, with a line, and uploads
nothing. Expectations live in each file's header (``# expect: FIELD | TEXT``)."""

from __future__ import annotations

import re
import socket
from pathlib import Path

import pytest

from companion.mission import upload_cli
from companion.mission.validate import check_file, errors

from .conftest import BROKEN

FILES = sorted(BROKEN.glob("*.yaml"))


def expectations(path: Path) -> list[tuple[str, str]]:
    out = []
    for line in path.read_text().splitlines():
        m = re.match(r"#\s*expect:\s*(.*?)\s*\|\s*(.*)$", line)
        if m:
            out.append((m.group(1), m.group(2)))
    return out


def test_corpus_is_big_enough() -> None:
    assert len(FILES) >= 30
    assert all(expectations(f) for f in FILES), "every broken file states what it expects"


@pytest.mark.parametrize("path", FILES, ids=[f.stem for f in FILES])
def test_broken_mission_reports_its_error(path: Path) -> None:
    _, problems = check_file(path)
    errs = errors(problems)
    assert errs, f"{path.name} was accepted"
    lines = path.read_text().splitlines()
    for field, text in expectations(path):
        hits = [p for p in errs if p.field == field and text in p.message]
        assert hits, f"{path.name}: no error on {field!r} containing {text!r}; got:\n" + "\n".join(
            str(p) for p in errs
        )
        p = hits[0]
        assert p.path == str(path)
        assert p.line is not None and 1 <= p.line <= max(len(lines), 1)
        # the line shown must be where the field is written (its last name on that line)
        last = re.split(r"[.\[\]]", field)[-1]
        written = any(re.search(rf"\b{re.escape(last)}\b\s*:", ln) for ln in lines)
        if field and not field.endswith("]") and written:
            assert last in lines[p.line - 1], f"line {p.line} of {path.name} is not {field}"
        assert str(p).startswith(f"{path}:{p.line} ")


def test_all_errors_reported_at_once() -> None:
    _, problems = check_file(BROKEN / "many_errors.yaml")
    fields = {p.field for p in errors(problems)}
    assert {"route.speed", "formation.spacing", "vehicles[1].role"} <= fields


def test_broken_missions_upload_nothing(capsys: pytest.CaptureFixture[str]) -> None:
    """`companion upload` validates first: no datagram leaves for an invalid mission."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))  # a port from the OS; the listener must stay silent
    port = sock.getsockname()[1]
    sock.setblocking(False)
    try:
        for path in FILES:
            rc = upload_cli.main(
                [str(path), "--connect", f"udpout://127.0.0.1:{port}", "--timeout", "0.3"]
            )
            assert rc == 1, path.name
            err = capsys.readouterr().err
            assert "nothing uploaded" in err
        with pytest.raises(BlockingIOError):
            sock.recv(2048)
    finally:
        sock.close()
