"""The report's inputs hash: every mission file it flew and every project module that ran.

The header names one hash over these files instead of a commit (which goes stale as soon as
anything is committed); ``reproduction.json`` lists each file's own hash, so a test can tell
that the committed report still matches the tree and which input changed.
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

CODE_PACKAGES = ("companion", "sitl_mock")


def file_sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def loaded_code(root: Path) -> set[Path]:
    """Source files of the project's modules imported in this process (the code that ran)."""
    out = set()
    for mod in list(sys.modules.values()):
        f = getattr(mod, "__file__", None)
        if not f or not f.endswith(".py"):
            continue
        p = Path(f).resolve()
        try:
            rel = p.relative_to(root)
        except ValueError:
            continue
        if rel.parts and rel.parts[0] in CODE_PACKAGES:
            out.add(p)
    return out


def inputs_table(root: Path, files: set[Path]) -> dict[str, str]:
    """Relative path -> sha256, sorted (missions outside ``root`` keep their absolute path)."""
    rows = {}
    for p in files:
        p = p.resolve()
        key = str(p.relative_to(root)) if p.is_relative_to(root) else str(p)
        rows[key] = file_sha(p)
    return dict(sorted(rows.items()))


def combined(table: dict[str, str]) -> str:
    """One short hash over the table (path and content of every input)."""
    h = hashlib.sha256()
    for path, sha in sorted(table.items()):
        h.update(f"{path}\0{sha}\n".encode())
    return h.hexdigest()[:16]


def current(root: Path, table: dict[str, str]) -> str:
    """The combined hash of the same files as they are now (a missing file hashes as empty)."""
    now = {}
    for path in table:
        p = Path(path) if Path(path).is_absolute() else root / path
        now[path] = file_sha(p) if p.exists() else ""
    return combined(now)
