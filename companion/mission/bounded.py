"""Bounded loading of files a user (or anyone who can hand one over) supplies: YAML, JSON.

Missions and fleet files are data, so loading them must end quickly whatever they hold:
- a size limit, checked before the file is read whole;
- libyaml's ``CSafeLoader`` where PyYAML has it; without it the pure-Python ``SafeLoader``,
  with one logged warning (never a silent fallback);
- one streaming pass over the parser's events, before anything is built, that refuses
  nesting deeper than ``max_depth`` (Python recursion would otherwise blow up), recursive
  aliases, and aliases that expand past ``max_nodes`` (the "billion laughs" bomb: a few lines
  whose expansion is 10^9 nodes).
For JSON (QGroundControl plans) ``load_json`` applies the size and depth limits the same way.
Errors are ``BoundError`` with the 1-based line where the limit was crossed.
"""

from __future__ import annotations

import json
import logging
import os
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

log = logging.getLogger(__name__)

MB = 1024 * 1024


@dataclass(frozen=True)
class Limits:
    """Bounds on one user-supplied file; ``from_env`` lets an operator raise them."""

    max_bytes: int = 4 * MB
    max_depth: int = 64
    max_nodes: int = 100_000  # after alias expansion (a 5000-waypoint route is ~30,000)
    max_vehicles: int = 254  # MAVLink system ids 1..254
    max_duration_s: float = 24 * 3600.0

    @classmethod
    def from_env(cls) -> Limits:
        """``COMPANION_MAX_FILE_MB`` raises the size limit (e.g. for very long routes)."""
        mb = os.environ.get("COMPANION_MAX_FILE_MB")
        if mb is None:
            return cls()
        try:
            value = float(mb)
        except ValueError:
            raise ValueError(f"COMPANION_MAX_FILE_MB={mb!r} is not a number") from None
        if not 0 < value <= 1024:
            raise ValueError(f"COMPANION_MAX_FILE_MB={mb!r} must be in (0, 1024]")
        return cls(max_bytes=int(value * MB))


class BoundError(ValueError):
    """A file past one of the ``Limits`` (``line`` is 1-based, or None for the whole file)."""

    def __init__(self, line: int | None, message: str) -> None:
        self.line = line
        self.message = message
        super().__init__(f"line {line}: {message}" if line else message)


def _pick_loader() -> type:
    loader = getattr(yaml, "CSafeLoader", None)
    if loader is None:
        log.warning(
            "PyYAML has no libyaml (CSafeLoader): mission and fleet files are read with the "
            "slower pure-Python SafeLoader; install PyYAML with libyaml for faster loading"
        )
        return yaml.SafeLoader
    return loader


LOADER: type = _pick_loader()


def read_bounded(path: str | Path, limits: Limits) -> str:
    """The file's text, refusing files over ``limits.max_bytes`` without reading them whole.

    Raises OSError / UnicodeDecodeError for the caller to word, BoundError for the size.
    """
    with open(path, "rb") as fh:
        data = fh.read(limits.max_bytes + 1)
    if len(data) > limits.max_bytes:
        raise BoundError(None, _too_big(limits))
    return data.decode("utf-8")


def _too_big(limits: Limits) -> str:
    return (
        f"file is larger than {limits.max_bytes / MB:g} MB "
        "(set COMPANION_MAX_FILE_MB to allow more)"
    )


def check_events(text: str, limits: Limits) -> None:
    """Stream the parser's events once and raise BoundError at the first limit crossed.

    Counts each node once, an alias as the size of the node it names (so the count is the
    size of what loading would build), without building anything.
    """
    if len(text.encode("utf-8", "surrogatepass")) > limits.max_bytes:
        raise BoundError(None, _too_big(limits))
    sizes: dict[str, int] = {}
    open_anchors: set[str] = set()
    stack: list[list[Any]] = [[None, 0]]  # [anchor, nodes so far] per open collection
    total = 0
    for ev in yaml.parse(text, Loader=LOADER):
        line = ev.start_mark.line + 1 if ev.start_mark is not None else None
        if isinstance(ev, yaml.CollectionStartEvent):
            if len(stack) > limits.max_depth:
                raise BoundError(line, f"nested deeper than {limits.max_depth} levels")
            if ev.anchor is not None:
                open_anchors.add(ev.anchor)
            stack.append([ev.anchor, 1])
            n = 1
        elif isinstance(ev, yaml.CollectionEndEvent):
            anchor, size = stack.pop()
            if anchor is not None:
                sizes[anchor] = size
                open_anchors.discard(anchor)
            stack[-1][1] += size
            continue
        elif isinstance(ev, yaml.ScalarEvent):
            if ev.anchor is not None:
                sizes[ev.anchor] = 1
            stack[-1][1] += 1
            n = 1
        elif isinstance(ev, yaml.AliasEvent):
            if ev.anchor in open_anchors:
                raise BoundError(line, f"alias *{ev.anchor} refers to a node that contains it")
            n = 1 if ev.anchor is None else sizes.get(ev.anchor, 1)  # unknown: the composer's error
            stack[-1][1] += n
        else:
            continue
        total += n
        if total > limits.max_nodes:
            raise BoundError(
                line,
                f"the document expands to more than {limits.max_nodes} values "
                "(aliases multiplying a node: an alias bomb?)",
            )


def compose(text: str) -> yaml.Node | None:
    """The node tree (for line numbers); call ``check_events`` first."""
    return yaml.compose(text, Loader=LOADER)


def open_document(text: str, limits: Limits) -> tuple[yaml.Node | None, Callable[[], Any]]:
    """Check, then compose once: (root node, build) where ``build()`` makes the Python data.

    The caller can look at the node tree (line numbers, sizes of lists) before paying for
    construction. BoundError for a limit, yaml.YAMLError for bad YAML.
    """
    check_events(text, limits)
    loader = LOADER(text)
    try:
        root = loader.get_single_node()
    except RecursionError:
        loader.dispose()
        raise BoundError(None, "nested too deeply to load") from None

    def build() -> Any:
        try:
            return None if root is None else loader.construct_document(root)
        except RecursionError:
            raise BoundError(None, "nested too deeply to load") from None
        finally:
            loader.dispose()

    return root, build


def load(text: str, limits: Limits) -> Any:
    """Bounded ``safe_load``: BoundError for a limit, yaml.YAMLError for bad YAML."""
    return open_document(text, limits)[1]()


_JSON_STRING = re.compile(r'"(?:[^"\\\n]|\\.)*"')
_JSON_BRACKET = re.compile(r"[\[\]{}]")


def check_json_depth(text: str, limits: Limits) -> None:
    """Refuse JSON nested deeper than ``limits.max_depth`` (a linear scan, before parsing)."""
    stripped = _JSON_STRING.sub('""', text)
    depth = 0
    for m in _JSON_BRACKET.finditer(stripped):
        if m.group() in "[{":
            depth += 1
            if depth > limits.max_depth:
                line = stripped.count("\n", 0, m.start()) + 1
                raise BoundError(line, f"nested deeper than {limits.max_depth} levels")
        else:
            depth -= 1


def load_json(text: str, limits: Limits) -> Any:
    """Bounded ``json.loads``: BoundError for a limit, ValueError for bad JSON."""
    if len(text.encode("utf-8", "surrogatepass")) > limits.max_bytes:
        raise BoundError(None, _too_big(limits))
    check_json_depth(text, limits)
    try:
        return json.loads(text)
    except RecursionError:
        raise BoundError(None, "nested too deeply to load") from None
