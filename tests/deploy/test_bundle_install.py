"""A rendered bundle installs offline, exactly: its wheelhouse (the project wheel built from
this checkout + every dependency, hash-locked) goes into a fresh venv with no index
reachable, and the same bundle installs the same venv twice.

The real wheelhouse is built once per test session (pip download for this machine's
platform: the build needs this machine's package index, the install must not); only the
slow test uses it (``make test-slow``). The refusals are tested on a small wheelhouse of two
hand-made wheels, with no index and no pip download, so the suite needs no network."""

from __future__ import annotations

import importlib.metadata as md
import json
import os
import shutil
import socket
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from companion.deploy.fleet import FleetError, host_platform, host_python, load_fleet
from companion.deploy.render import render_fleet
from companion.deploy.wheelhouse import (
    LOCK,
    TARGET,
    build_project_wheel,
    build_wheelhouse,
    verify_wheelhouse,
    write_lock,
)

from .conftest import fleet_dict, write_fleet


def closed_port() -> int:
    """A port nothing listens on (bound then released: connecting is refused)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="session")
def wheelhouse(tmp_path_factory) -> Path:
    base = tmp_path_factory.mktemp("wheelhouse")
    wheel = build_project_wheel(base / "project")
    return build_wheelhouse(base / host_platform(), host_platform(), host_python(), wheel).directory


def _wheel(directory: Path, name: str, version: str, requires: list[str]) -> Path:
    """A minimal, valid pure-Python wheel (metadata only)."""
    dist = f"{name.replace('-', '_')}-{version}"
    path = directory / f"{dist}-py3-none-any.whl"
    meta = f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n" + "".join(
        f"Requires-Dist: {r}\n" for r in requires
    )
    files = {
        f"{dist}.dist-info/METADATA": meta,
        f"{dist}.dist-info/WHEEL": "Wheel-Version: 1.0\nGenerator: test\nRoot-Is-Purelib: true\n"
        "Tag: py3-none-any\n",
    }
    record = "".join(f"{f},,\n" for f in files) + f"{dist}.dist-info/RECORD,,\n"
    with zipfile.ZipFile(path, "w") as z:
        for f, text in {**files, f"{dist}.dist-info/RECORD": record}.items():
            z.writestr(f, text)
    return path


@pytest.fixture(scope="session")
def small_wheelhouse(tmp_path_factory) -> Path:
    """The project's name and version plus one dependency, locked: no index, no download."""
    d = tmp_path_factory.mktemp("small-wheelhouse")
    _wheel(d, "formation-companion", md.version("formation-companion"), ["annotated-types"])
    _wheel(d, "annotated-types", "0.7.0", [])
    write_lock(d)
    (d / TARGET).write_text(json.dumps({"platform": host_platform(), "python": host_python()}))
    return d


def offline_env(tmp_path: Path) -> dict[str, str]:
    """No index, no proxy, no pip config, no find-links: only the bundle's own wheels."""
    dead = f"http://127.0.0.1:{closed_port()}"
    env = {k: v for k, v in os.environ.items() if not k.startswith("PIP_")}
    env.update(
        PIP_INDEX_URL=f"{dead}/simple",
        PIP_EXTRA_INDEX_URL=f"{dead}/extra",
        PIP_FIND_LINKS=str(tmp_path / "no-such-dir"),
        PIP_CONFIG_FILE="/dev/null",
        HTTP_PROXY=dead,
        HTTPS_PROXY=dead,
        PYTHON=sys.executable,
        HOME=str(tmp_path),
    )
    return env


def install(bundle: Path, target: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(bundle / "install-venv.sh"), "--no-compile", str(target)],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )


def locked(lock: Path) -> dict[str, str]:
    out = {}
    for line in lock.read_text().splitlines():
        if line and not line.startswith("#"):
            name, version = line.split(" ")[0].split("==")
            out[name] = version
    return out


@pytest.mark.slow  # installs numpy, scipy, matplotlib ... into a fresh venv (~1-2 min)
@pytest.mark.timeout(600)
def test_bundle_installs_offline_exactly_and_twice_the_same(fleet_dir, tmp_path, wheelhouse):
    path = fleet_dir / "fleet.yaml"
    bundles = render_fleet(load_fleet(path), path, tmp_path / "out", {host_platform(): wheelhouse})
    b = bundles[0].directory
    lock = b / "wheelhouse" / LOCK
    pins = locked(lock)
    assert pins["formation-companion"] == md.version("formation-companion")
    assert {"numpy", "pymavlink", "pydantic", "pyyaml"} <= set(pins)
    for name in ("numpy", "pymavlink", "pydantic", "pyyaml", "scipy"):  # what this machine runs
        assert pins[name] == md.version(name), name
    assert "--upgrade" not in (b / "install.sh").read_text()
    assert "--no-index --find-links" in (b / "install-venv.sh").read_text()

    target = tmp_path / "opt"
    env = offline_env(tmp_path)
    first = install(b, target, env)
    assert first.returncode == 0, first.stdout + first.stderr
    venv = target / "venv"
    assert venv.is_symlink()
    freeze = subprocess.run(
        [str(venv / "bin/python"), "-m", "pip", "list", "--format=json"],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    installed = {
        d["name"].lower().replace("_", "-"): d["version"]
        for d in json.loads(freeze.stdout)
        if d["name"].lower() not in ("pip", "setuptools", "wheel")
    }
    assert installed == pins  # exactly the lock: nothing more, nothing else
    res = subprocess.run(
        [str(venv / "bin/companion"), "deploy", "check", "--help"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0 and "fleet" in res.stdout

    stamp = (venv.resolve() / ".installed").stat().st_mtime_ns
    second = install(b, target, env)
    assert second.returncode == 0, second.stdout + second.stderr
    assert "already installed from this lock" in second.stdout
    assert (venv.resolve() / ".installed").stat().st_mtime_ns == stamp
    assert os.readlink(venv) == f"venvs/{venv.resolve().name}"


@pytest.mark.timeout(600)
def test_a_tampered_wheel_is_refused(fleet_dir, tmp_path, small_wheelhouse):
    wheelhouse = small_wheelhouse
    path = fleet_dir / "fleet.yaml"
    (b, *_) = render_fleet(load_fleet(path), path, tmp_path / "out", {host_platform(): wheelhouse})
    # render refuses a wheelhouse whose files no longer match the lock
    bad = tmp_path / "bad-wheelhouse"
    shutil.copytree(wheelhouse, bad)
    victim = next(bad.glob("annotated_types-*.whl"))
    victim.write_bytes(victim.read_bytes() + b"\0")
    assert any(
        "does not match its hash" in p
        for p in verify_wheelhouse(bad, host_platform(), host_python())
    )
    with pytest.raises(FleetError, match="does not match its hash"):
        render_fleet(load_fleet(path), path, tmp_path / "out2", {host_platform(): bad})
    # and install-venv.sh (pip --require-hashes) refuses one changed inside a bundle
    w = next((b.directory / "wheelhouse").glob("annotated_types-*.whl"))  # pip's first
    data = w.read_bytes()
    w.unlink()  # a hard link to the session's wheelhouse: replace, do not edit in place
    w.write_bytes(data + b"\0")
    res = install(b.directory, tmp_path / "opt", offline_env(tmp_path))
    assert res.returncode != 0
    assert "hash" in (res.stdout + res.stderr).lower()
    assert not (tmp_path / "opt" / "venv").exists()


def test_wheelhouse_for_another_target_is_refused(fleet_dir, tmp_path, small_wheelhouse):
    wheelhouse = small_wheelhouse
    data = fleet_dict("mission.yaml")
    data["fleet"]["python"] = "3.99"
    path = write_fleet(fleet_dir, data)
    with pytest.raises(FleetError, match="not .* / Python 3.99"):
        render_fleet(load_fleet(path), path, tmp_path / "out", {host_platform(): wheelhouse})


def test_bundle_without_wheels_says_so(fleet_dir, tmp_path):
    path = fleet_dir / "fleet.yaml"
    (b, *_) = render_fleet(load_fleet(path), path, tmp_path / "out")
    res = install(b.directory, tmp_path / "opt", offline_env(tmp_path))
    assert res.returncode == 1 and "requirements.lock is missing" in res.stderr


def test_signed_unit_passes_systemd_analyze_verify(fleet_dir, tmp_path):
    """The unit with the signed bus (--swarm-key/--swarm-bind) is one systemd accepts."""
    install_dir = tmp_path / "opt"
    (install_dir / "venv" / "bin").mkdir(parents=True)
    (install_dir / "venv" / "bin" / "companion").symlink_to(
        Path(sys.executable).parent / "companion"
    )
    data = fleet_dict("mission.yaml")
    data["fleet"].update(
        install_dir=str(install_dir),
        config_dir=str(tmp_path / "etc"),
        log_dir=str(tmp_path / "log"),
    )
    path = write_fleet(fleet_dir, data)
    (b, *_) = render_fleet(load_fleet(path), path, tmp_path / "out")
    unit = b.directory / "companion-agent.service"
    text = unit.read_text()
    assert "--swarm-bind ${COMPANION_SWARM_BIND} --swarm-key ${COMPANION_SWARM_KEY}" in text
    assert (
        "COMPANION_PEERS=2@10.42.0.12:14600,3@10.42.0.13:14600"
        in (b.directory / "agent.env").read_text()
    )
    res = subprocess.run(
        ["systemd-analyze", "verify", str(unit)], capture_output=True, text=True, timeout=60
    )
    problems = [
        line
        for line in res.stderr.splitlines()
        if "companion-agent.service" in line and "Special user" not in line
    ]
    assert res.returncode == 0 and not problems, res.stderr
