"""``companion fly`` and ``make demo`` as a user runs them: real processes, real UDP.

Both fly a whole mission against the in-process mock fleet of the ``companion`` process and
must exit 0 (every agent completed, no collision), print the summary and write the logs.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from tests.agent.ports import block

from .conftest import BIN, FAST_PHASES, QUICK_LINE, ROOT, assert_clean_output, env


def port_args() -> list[str]:
    p = block()
    return [
        f"--connect-base={p.connect}",
        f"--fleet-bind-base={p.fleet}",
        f"--gcs-bind-base={p.gcs}",
        f"--swarm-base={p.swarm}",
    ]


def check_flight(out_json: Path, logs: Path, text: str, n: int) -> dict:
    assert_clean_output(text, "companion fly")
    s = json.loads(out_json.read_text())
    assert len(s["agents"]) == n
    for vid, r in s["agents"].items():
        assert r["outcome"] == "completed", (vid, r)
        assert r["landed"], vid
    assert s["collisions"] == 0
    assert s["min_separation_m"] > s["warning_radius_m"] * 0.5
    for vid in s["agents"]:
        assert (logs / f"vehicle{vid}.tlog").stat().st_size > 0
        assert (logs / f"vehicle{vid}_ticks.csv").read_text().startswith("t,phase,mode")
    assert f"flown by {n} agents" in text and "minimum separation" in text
    return s


@pytest.mark.slow
@pytest.mark.timeout(240)
def test_companion_fly_cli_flies_the_quick_line_mission(tmp_path: Path) -> None:
    out, logs = tmp_path / "fly.json", tmp_path / "logs"
    params = [f"--param={k}={v}" for k, v in FAST_PHASES.items()]
    cmd = [str(BIN / "companion"), "fly", str(QUICK_LINE), *port_args(), *params,
           "--json", str(out), "--log-dir", str(logs)]  # fmt: skip
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=200, env=env())
    text = res.stdout + res.stderr
    assert res.returncode == 0, text[-3000:]
    s = check_flight(out, logs, text, 3)
    assert all(r["formation_changes"] for r in s["agents"].values())  # line abreast -> astern


def test_companion_fly_cli_rejects_a_bad_mission_before_flying(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(QUICK_LINE.read_text().replace("speed: 3.0", "speed: -3.0"))
    res = subprocess.run(
        [str(BIN / "companion"), "fly", str(bad), *port_args(), "--json", str(tmp_path / "o")],
        capture_output=True, text=True, timeout=60, env=env(),
    )  # fmt: skip
    assert res.returncode != 0
    assert "bad.yaml" in res.stderr and "speed" in res.stderr, res.stderr
    assert "Traceback" not in res.stderr
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_make_demo_flies_the_demo_mission(tmp_path: Path) -> None:
    """What ``make demo`` runs (quick take-off/landing parameters, ports of this test)."""
    make = shutil.which("make")
    assert make is not None, "make is needed to run `make demo`"
    out, logs = tmp_path / "demo.json", tmp_path / "logs"
    demo_args = " ".join(["--quick", *port_args(), f"--json={out}", f"--log-dir={logs}"])
    # -o: never reinstall the venv from inside a test; BIN: this test's interpreter
    cmd = [make, "-s", "-C", str(ROOT), "-o", ".venv/.installed-stamp", "demo",
           f"BIN={BIN}", f"DEMO_ARGS={demo_args}"]  # fmt: skip
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=280, env=env())
    text = res.stdout + res.stderr
    assert res.returncode == 0, text[-3000:]
    assert text.startswith("demo: starting a 3-vehicle mock fleet"), text[:500]
    s = check_flight(out, logs, text, 3)
    assert s["mission"] == "demo"
    # the followers swap sides behind the leader: both change formation, nobody collides
    assert all(r["formation_changes"] for r in s["agents"].values())
