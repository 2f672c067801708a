"""Writing QGroundControl ``.params`` files (what QGC's "Load from file" reads).

Reading them is ``sitl_mock.params.read_params_file`` — the loader the mock itself uses, so a
bundle's file is checked by the same code that loads it into a vehicle.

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
