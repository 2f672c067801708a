"""Problems found in a mission file, each pinned to a file, a line and a field.

A pilot fixing a mission needs "missions/x.yaml:23 route.waypoints[2].pos: ..." rather than a
Python traceback, so every check reports through ``Problem`` and the YAML node tree (composed
once, safely) maps a field path to the line it was written on.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import yaml

from . import bounded

Loc = tuple[str | int, ...]
Severity = Literal["error", "warning"]


@dataclass(frozen=True)
class Problem:
    """One thing wrong (``error``) or worth a look (``warning``) in a mission file."""

    path: str
    line: int | None
    field: str
    message: str
    severity: Severity = "error"

    def __str__(self) -> str:
        where = f"{self.path}:{self.line}" if self.line is not None else self.path
        label = "" if self.severity == "error" else "warning: "
        field = f" {self.field}:" if self.field else ""
        return f"{where}{field} {label}{self.message}"

    def without_path(self) -> str:
        """'line 23 route.waypoints[2].pos: ...' for callers that name the file themselves."""
        where = f"line {self.line}" if self.line is not None else ""
        field = f" {self.field}:" if self.field else (":" if where else "")
        label = "" if self.severity == "error" else "warning: "
        return f"{where}{field} {label}{self.message}".strip()

    @property
    def is_error(self) -> bool:
        return self.severity == "error"


def loc_to_field(loc: Sequence[str | int]) -> str:
    """('route', 'waypoints', 2, 'pos') -> 'route.waypoints[2].pos'."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


class LineIndex:
    """Maps a field path to its line in the YAML text (1-based), from a composed node tree."""

    def __init__(self, root: yaml.Node | None) -> None:
        self.root = root

    @classmethod
    def from_text(cls, text: str) -> LineIndex:
        """Compose ``text`` (bound it first with ``bounded.check_events``)."""
        try:
            return cls(bounded.compose(text))
        except (yaml.YAMLError, RecursionError):
            return cls(None)

    def line(self, loc: Sequence[str | int]) -> int | None:
        """Line of the deepest node on ``loc`` that exists (the key's line for a mapping entry).

        Path parts that name no node (pydantic adds union tags and '[key]' markers) are
        skipped, so the line is always that of the closest thing the pilot wrote.
        """
        node = self.root
        if node is None:
            return None
        line = node.start_mark.line + 1
        for part in loc:
            if isinstance(node, yaml.MappingNode):
                hit = None
                for k, v in node.value:
                    if isinstance(k, yaml.ScalarNode) and str(k.value) == str(part):
                        hit = (k, v)
                        break
                if hit is None:
                    continue
                line = hit[0].start_mark.line + 1
                node = hit[1]
            elif isinstance(node, yaml.SequenceNode) and isinstance(part, int):
                if 0 <= part < len(node.value):
                    node = node.value[part]
                    line = node.start_mark.line + 1
            # scalars: nothing deeper to find
        return line

    def duplicate_keys(self) -> list[tuple[Loc, int, int]]:
        """Keys written twice in one mapping: (path, first line, second line).

        YAML loaders silently keep the last value, which can hide a typo'd flight. A node
        reached again through an alias is walked once (aliases share nodes), so the walk is
        linear in the file, whatever its aliases multiply.
        """
        out: list[tuple[Loc, int, int]] = []
        visited: set[int] = set()

        todo: list[tuple[yaml.Node | None, Loc]] = [(self.root, ())]
        while todo:  # a stack, not recursion: deep nesting cannot exhaust Python's stack
            node, loc = todo.pop()
            if node is None or id(node) in visited:
                continue
            visited.add(id(node))
            if isinstance(node, yaml.MappingNode):
                seen: dict[str, int] = {}
                children = []
                for k, v in node.value:
                    key = str(k.value) if isinstance(k, yaml.ScalarNode) else "?"
                    ln = k.start_mark.line + 1
                    if key in seen:
                        out.append(((*loc, key), seen[key], ln))
                    else:
                        seen[key] = ln
                    children.append((v, (*loc, key)))
                todo.extend(reversed(children))
            elif isinstance(node, yaml.SequenceNode):
                todo.extend(reversed([(v, (*loc, i)) for i, v in enumerate(node.value)]))
        return out
