"""Export the mission schema as JSON Schema, so editors can validate and complete YAML.

``missions/schema.json`` is generated from the pydantic models (never edited by hand); a test
checks the committed file is current. Regenerate with ``python -m companion.mission.json_schema``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from .schema import Mission

SCHEMA_PATH = Path(__file__).resolve().parents[2] / "missions" / "schema.json"


def mission_json_schema() -> dict[str, Any]:
    """JSON Schema (draft 2020-12) of a mission file."""
    schema = Mission.model_json_schema(mode="validation")
    out: dict[str, Any] = {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": "https://formation-companion.invalid/missions/schema.json",
        "title": "Formation mission",
        "description": (
            "A formation flight for the companion stack. Positions [north, east, up] m about "
            "origin; offsets [forward, right, up] m; speeds m/s; times s; angles degrees."
        ),
    }
    out.update({k: v for k, v in schema.items() if k not in ("title", "description")})
    return out


def render() -> str:
    return json.dumps(mission_json_schema(), indent=2, sort_keys=False) + "\n"


def write_schema(path: str | Path = SCHEMA_PATH) -> Path:
    p = Path(path)
    p.write_text(render())
    return p


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="write or check missions/schema.json")
    ap.add_argument("--out", default=str(SCHEMA_PATH))
    ap.add_argument("--check", action="store_true", help="exit 1 if the file is out of date")
    a = ap.parse_args(argv)
    if a.check:
        current = Path(a.out).read_text() if Path(a.out).exists() else ""
        if current != render():
            print(f"{a.out} is out of date: run python -m companion.mission.json_schema")
            return 1
        return 0
    print(f"wrote {write_schema(a.out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
