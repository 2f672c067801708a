"""The fleet wheelhouse: the project's own wheel and every dependency, locked with hashes.

A companion computer in the field is often offline, and must never install whatever an
index serves under our name. So ``deploy render`` builds, once per target platform:
- the project wheel from the running source tree (``pip wheel --no-deps``), its version
  checked against the running one;
- every dependency as a binary wheel for that platform and Python
  (``pip download --platform manylinux..._ARCH --only-binary=:all:``), pinned to the versions
  this machine runs (its installed distributions are the constraints);
- ``requirements.lock``: ``name==version --hash=sha256:...`` for every file.
``install-venv.sh`` then installs with ``--no-index --require-hashes`` from that folder only.

Limitation: pip evaluates dependency markers against this machine, not the target (pip's
``--platform`` does not change ``platform_machine`` markers); none of our dependencies uses one.
"""

from __future__ import annotations

import hashlib
import importlib.metadata as md
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

PROJECT = "formation-companion"
LOCK = "requirements.lock"
TARGET = "target.json"  # {"platform": ..., "python": ...} the wheels were chosen for
# manylinux tags pip may pick for each architecture (newest glibc baseline last)
MANYLINUX = ("manylinux2014", "manylinux_2_17", "manylinux_2_27", "manylinux_2_28")


class WheelhouseError(RuntimeError):
    """Building a wheelhouse failed; the message says which step and pip's last words."""


@dataclass(frozen=True)
class Wheelhouse:
    platform: str
    python: str
    directory: Path

    @property
    def lock(self) -> Path:
        return self.directory / LOCK


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def wheel_name_version(filename: str) -> tuple[str, str]:
    """'numpy-2.4.6-cp311-cp311-manylinux_2_28_x86_64.whl' -> ('numpy', '2.4.6')."""
    if not filename.endswith(".whl") or filename.count("-") < 4:
        raise WheelhouseError(f"{filename!r} is not a wheel file name")
    name, version = filename.split("-")[:2]
    return _norm(name), version


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _pip(args: list[str], what: str) -> None:
    res = subprocess.run(
        [sys.executable, "-m", "pip", *args], capture_output=True, text=True, timeout=900
    )
    if res.returncode != 0:
        tail = "\n".join((res.stdout + res.stderr).strip().splitlines()[-12:])
        raise WheelhouseError(f"{what} failed (pip exit {res.returncode}):\n{tail}")


def source_tree() -> Path:
    """The checkout the running ``companion`` package comes from."""
    import companion

    root = Path(companion.__file__).resolve().parent.parent
    if not (root / "pyproject.toml").is_file():
        raise WheelhouseError(
            f"companion runs from {root}, which is not a source checkout (no pyproject.toml): "
            "render from a checkout, or give the project wheel with --wheel FILE"
        )
    return root


def build_project_wheel(dest: Path, source: Path | None = None) -> Path:
    """``pip wheel --no-deps`` of the source tree; its version must be the running one."""
    source = source or source_tree()
    dest.mkdir(parents=True, exist_ok=True)
    _pip(["wheel", "--no-deps", "--quiet", "-w", str(dest), str(source)], "building the wheel")
    wheels = sorted(dest.glob("formation_companion-*.whl"))
    if len(wheels) != 1:
        raise WheelhouseError(f"expected one project wheel in {dest}, found {len(wheels)}")
    check_project_wheel(wheels[0])
    return wheels[0]


def check_project_wheel(wheel: Path) -> None:
    name, version = wheel_name_version(wheel.name)
    if name != PROJECT:
        raise WheelhouseError(f"{wheel.name} is not a {PROJECT} wheel")
    running = md.version(PROJECT)
    if version != running:
        raise WheelhouseError(
            f"{wheel.name} is version {version}, but this companion is {running}: "
            "the bundle must carry the version that rendered it"
        )


def running_pins() -> list[str]:
    """'name==version' of every distribution this interpreter runs (except the project)."""
    pins = {}
    for dist in md.distributions():
        name = dist.metadata["Name"]
        if name and _norm(name) != PROJECT:
            pins[_norm(name)] = f"{_norm(name)}=={dist.version}"
    return [pins[k] for k in sorted(pins)]


def build_wheelhouse(
    dest: Path, platform: str, python: str, project_wheel: Path, pins: list[str] | None = None
) -> Wheelhouse:
    """Download every dependency of ``project_wheel`` for ``platform``/``python`` into ``dest``
    (which must not exist) and write the hash lock. Needs an index (this machine's pip)."""
    if dest.exists():
        raise WheelhouseError(f"{dest} already exists")
    check_project_wheel(project_wheel)
    tmp = Path(tempfile.mkdtemp(prefix=".wheelhouse-", dir=dest.parent))
    try:
        constraints = tmp / "constraints.txt"
        constraints.write_text("\n".join(running_pins() if pins is None else pins) + "\n")
        plat_args = [a for tag in MANYLINUX for a in ("--platform", f"{tag}_{platform}")]
        _pip(
            [
                "download",
                "--quiet",
                "--dest",
                str(tmp),
                "--only-binary=:all:",
                *plat_args,
                "--python-version",
                python,
                "--implementation",
                "cp",
                "-c",
                str(constraints),
                str(project_wheel),
            ],
            f"downloading the dependencies for {platform} / Python {python}",
        )
        constraints.unlink()
        write_lock(tmp)
        (tmp / TARGET).write_text(json.dumps({"platform": platform, "python": python}) + "\n")
        os.replace(tmp, dest)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return Wheelhouse(platform, python, dest)


def write_lock(directory: Path) -> Path:
    """``requirements.lock`` naming every wheel in ``directory`` with its sha256."""
    lines = []
    seen: dict[str, str] = {}
    for whl in sorted(directory.glob("*.whl")):
        name, version = wheel_name_version(whl.name)
        if name in seen:
            raise WheelhouseError(f"two wheels for {name}: {seen[name]} and {whl.name}")
        seen[name] = whl.name
        lines.append(f"{name}=={version} --hash=sha256:{sha256(whl)}")
    if PROJECT not in seen:
        raise WheelhouseError(f"{directory} has no {PROJECT} wheel")
    lock = directory / LOCK
    lock.write_text(
        "# Every wheel in this folder, pinned with its hash; pip install --require-hashes\n"
        + "\n".join(lines)
        + "\n"
    )
    return lock


def verify_wheelhouse(directory: Path, platform: str, python: str) -> list[str]:
    """Problems with a wheelhouse: built for another target, a locked file missing or
    changed, or a wheel the lock does not name."""
    lock = directory / LOCK
    if not lock.is_file():
        return [f"{lock} is missing"]
    try:
        target = json.loads((directory / TARGET).read_text())
    except (OSError, ValueError):
        return [f"{directory / TARGET} is missing or unreadable"]
    if target != {"platform": platform, "python": python}:
        return [
            f"{directory} was built for {target.get('platform')} / Python "
            f"{target.get('python')}, not {platform} / Python {python}"
        ]
    locked: dict[str, str] = {}
    for line in lock.read_text().splitlines():
        if line and not line.startswith("#"):
            req, _, h = line.partition(" --hash=sha256:")
            locked[req.split("==")[0]] = h
    problems = []
    present = {}
    for whl in directory.glob("*.whl"):
        name, _ = wheel_name_version(whl.name)
        present[name] = whl
        if name not in locked:
            problems.append(f"{whl.name} is not in {LOCK}")
        elif sha256(whl) != locked[name]:
            problems.append(f"{whl.name} does not match its hash in {LOCK}")
    problems += [
        f"{name} is locked but its wheel is missing" for name in locked if name not in present
    ]
    return problems


def copy_wheelhouse(src: Path, dest: Path) -> None:
    """Hard links where the file system allows (a fleet shares one set of files), else copies."""
    dest.mkdir(parents=True)
    for f in sorted(src.iterdir()):
        if f.is_file() and not f.is_symlink():
            try:
                os.link(f, dest / f.name)
            except OSError:
                shutil.copy2(f, dest / f.name)
