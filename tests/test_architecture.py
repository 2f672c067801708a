"""docs/architecture.md's layer section is generated from the import contracts."""

from __future__ import annotations

from tests import architecture


def test_architecture_doc_matches_the_import_contracts() -> None:
    text = architecture.DOC.read_text()
    assert architecture.updated(text) == text, "run python -m tests.architecture"


def test_every_companion_package_is_in_a_layer() -> None:
    """The layers contract is exhaustive: a new package must be placed (lint-imports agrees)."""
    layers = next(c for c in architecture.contracts() if c["id"] == "layers")
    named = {m.strip() for line in layers["layers"] for m in line.split("|")}
    root = architecture.ROOT / "companion"
    found = {
        p.stem if p.is_file() else p.name
        for p in root.iterdir()
        if (p.is_dir() and (p / "__init__.py").exists())
        or (p.suffix == ".py" and p.name != "__init__.py")
    }
    assert found == named
