"""Regenerate ``formation.py`` from ``events.xml`` with pymavlink's own generator.

pymavlink's published common dialect lacks the events protocol (EVENT and friends), which PX4
sends on every link. ``events.xml`` adds those four messages on top of pymavlink's own
``common.xml``; mavgen writes one Python dialect that both the agent and the mock import.
The output is committed; ``tests/core/test_dialect.py`` regenerates it and fails when it is stale.

    python -m companion.dialect.generate            # rewrite formation.py
    python -m companion.dialect.generate --check    # exit 1 when formation.py is stale
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

import pymavlink
from pymavlink.generator import mavgen

HERE = Path(__file__).resolve().parent
XML = HERE / "events.xml"
OUTPUT = HERE / "formation.py"
# events.xml includes common.xml, which includes standard.xml and minimal.xml: mavgen resolves
# includes beside the including file, so they are copied from pymavlink's package next to ours.
INCLUDED = ("common.xml", "standard.xml", "minimal.xml")


def generate_text() -> str:
    """The dialect module mavgen writes for events.xml, as text."""
    defs = Path(pymavlink.__file__).resolve().parent / "dialects" / "v20"
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for name in INCLUDED:
            shutil.copy(defs / name, work / name)
        xml = work / "formation.xml"
        shutil.copy(XML, xml)
        out = work / "formation"
        opts = mavgen.Opts(
            output=str(out),
            wire_protocol=mavgen.mavparse.PROTOCOL_2_0,
            language="Python3",
            validate=True,
            strict_units=False,
        )
        if not mavgen.mavgen(opts, [str(xml)]):
            raise RuntimeError(f"mavgen failed on {XML}")
        return (work / "formation.py").read_text()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="fail when formation.py is stale")
    args = parser.parse_args(argv)
    text = generate_text()
    if args.check:
        if not OUTPUT.exists() or OUTPUT.read_text() != text:
            print(f"{OUTPUT} is stale: run python -m companion.dialect.generate", file=sys.stderr)
            return 1
        return 0
    OUTPUT.write_text(text)
    print(f"wrote {OUTPUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
