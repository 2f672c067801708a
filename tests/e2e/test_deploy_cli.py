"""``companion deploy render`` and ``companion deploy check`` as a user runs them (the console
script, in a working directory of their own): one bundle per vehicle, reported on stdout;
a broken fleet file names every problem and writes nothing.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import yaml

from .conftest import BIN, ROOT, env

EXAMPLE = ROOT / "deploy" / "fleet.example.yaml"
BUNDLE = {
    "companion-agent.service",
    "agent.env",
    "mission.yaml",
    "mavlink-router/main.conf",
    "install.sh",
    "install-venv.sh",
    "swarm.key",
    "README.md",
}
MARKER = ".formation-bundle"  # on disk beside the bundle's files: what render may replace


def deploy(cwd: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(BIN / "companion"), "deploy", *args],
        cwd=cwd, capture_output=True, text=True, timeout=60, env=env(),
    )  # fmt: skip


def files_of(d: Path) -> dict[str, bytes]:
    return {
        p.relative_to(d).as_posix(): p.read_bytes()
        for p in d.rglob("*")
        if p.is_file() and p.name != MARKER
    }


def test_deploy_render_cli_writes_one_bundle_per_vehicle(tmp_path: Path) -> None:
    res = deploy(tmp_path, "render", str(EXAMPLE), "--out", "out/bundles", "--no-wheels")
    assert res.returncode == 0, res.stderr
    assert res.stderr == ""
    ids = [v["id"] for v in yaml.safe_load(EXAMPLE.read_text())["vehicles"]]
    lines = res.stdout.splitlines()
    assert len(lines) == len(ids) == 3
    first = None
    for vid, line in zip(ids, lines, strict=True):
        m = re.fullmatch(rf"vehicle {vid}: (\S+) \((\d+) files\)", line)
        assert m, line
        d = tmp_path / m.group(1)  # relative to the user's working directory
        assert d.parent == tmp_path / "out" / "bundles"
        got = files_of(d)
        assert len(got) == int(m.group(2))
        assert set(got) == BUNDLE | {f"px4-vehicle-{vid}.params"}
        agent_env = got["agent.env"].decode()
        assert f"COMPANION_VEHICLE={vid}\n" in agent_env
        assert (d / "install.sh").stat().st_mode & 0o111, "install.sh must be executable"
        subprocess.run(["bash", "-n", str(d / "install.sh")], check=True, timeout=30)
        first = first or d
    assert first is not None
    # rendering again over the same directory gives the same bytes (a re-deploy is a no-op)
    before = files_of(first)
    again = deploy(tmp_path, "render", str(EXAMPLE), "--out", "out/bundles", "--no-wheels")
    assert again.returncode == 0 and again.stdout == res.stdout, again.stderr
    assert files_of(first) == before


def test_deploy_check_cli_accepts_the_example_fleet(tmp_path: Path) -> None:
    res = deploy(tmp_path, "check", str(EXAMPLE))
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == f"{EXAMPLE}: fleet of 3 vehicles is deployable"
    assert not any(tmp_path.iterdir()), "check must not write anything"


def test_deploy_cli_names_every_problem_and_writes_nothing(tmp_path: Path) -> None:
    data = yaml.safe_load(EXAMPLE.read_text())
    data["fleet"]["mission"] = str(ROOT / "missions" / "demo.yaml")
    data["vehicles"][1]["id"] = 1  # a duplicate system id
    bad = tmp_path / "fleet.yaml"
    bad.write_text(yaml.safe_dump(data))
    for action in (["render", "fleet.yaml", "--out", "out"], ["check", "fleet.yaml"]):
        res = deploy(tmp_path, *action)
        assert res.returncode == 1, (action, res.stdout, res.stderr)
        assert "Traceback" not in res.stderr
        assert res.stderr.startswith("fleet.yaml: "), res.stderr
        assert "vehicles[1].id: 1 is also used by vehicles[0]" in res.stderr
        assert not (tmp_path / "out").exists(), "a rejected fleet must not leave half a bundle"
    missing = deploy(tmp_path, "render", "nope.yaml", "--out", "out")
    assert missing.returncode == 1 and "Traceback" not in missing.stderr
    assert missing.stderr.startswith("nope.yaml: ") and "cannot read file" in missing.stderr
