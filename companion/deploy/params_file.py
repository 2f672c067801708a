"""QGroundControl ``.params`` files (what QGC's "Save to file" / "Load from file" use).

Format: '#' comment lines, then one tab-separated row per parameter:
``vehicle-id  component-id  name  value  type`` with type the MAV_PARAM_TYPE
(6 = INT32, 9 = REAL32 for PX4).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

MAV_PARAM_TYPE_INT32 = 6
MAV_PARAM_TYPE_REAL32 = 9


@dataclass(frozen=True)
class ParamRow:
    sysid: int
    compid: int
    name: str
    value: float | int
    type: int

    def format_value(self) -> str:
        if self.type == MAV_PARAM_TYPE_INT32:
            return str(int(self.value))
        return repr(float(self.value))


def write_params(path: str | Path, rows: list[ParamRow], header: str = "") -> None:
    lines = ["# Onboard parameters for a PX4 vehicle (QGroundControl .params format)"]
    lines += [f"# {h}" if h else "#" for h in header.splitlines()]
    lines.append("#")
    lines.append("# Vehicle-Id Component-Id Name Value Type")
    for r in rows:
        if len(r.name) > 16:
            raise ValueError(f"parameter name {r.name!r} is longer than MAVLink's 16 characters")
        lines.append(f"{r.sysid}\t{r.compid}\t{r.name}\t{r.format_value()}\t{r.type}")
    Path(path).write_text("\n".join(lines) + "\n")


def read_params(path: str | Path) -> list[ParamRow]:
    """Parse a .params file; raises ValueError naming the line of a malformed row."""
    rows: list[ParamRow] = []
    for n, line in enumerate(Path(path).read_text().splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        parts = s.split("\t") if "\t" in s else s.split()
        if len(parts) != 5:
            raise ValueError(f"{path}:{n}: expected 5 tab-separated fields, got {len(parts)}")
        try:
            sysid, compid, name, value, ptype = (
                int(parts[0]),
                int(parts[1]),
                parts[2],
                parts[3],
                int(parts[4]),
            )
            val: float | int = int(value) if ptype == MAV_PARAM_TYPE_INT32 else float(value)
        except ValueError:
            raise ValueError(f"{path}:{n}: malformed parameter row {s!r}") from None
        rows.append(ParamRow(sysid, compid, name, val, ptype))
    return rows
