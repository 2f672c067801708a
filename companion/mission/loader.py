"""Load a mission YAML safely and report every schema error at once, with its line.

Safe, bounded loading only (``bounded``: libyaml's CSafeLoader, a size limit, nesting,
alias-expansion, vehicle-count and duration caps): a mission file is data, never code, and
loading it ends quickly whatever it holds. Pydantic's error locations are mapped back to lines
through the composed node tree, and its messages are reworded for pilots ("must be greater than
0, got -3" rather than "Input should be ...").
"""

from __future__ import annotations

import difflib
import re
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError
from pydantic_core import ErrorDetails

from . import bounded
from .bounded import BoundError, Limits
from .problems import LineIndex, Loc, Problem, loc_to_field
from .schema import Mission


class MissionError(ValueError):
    """A mission file that cannot be flown.

    ``problems`` lists each as 'line N field: what' (the file is ``path``); ``details`` holds
    the same as ``Problem`` objects; ``str()`` gives one 'file:line field: what' per line.
    """

    def __init__(
        self, path: str, problems: list[str], details: list[Problem] | None = None
    ) -> None:
        self.path = path
        self.problems = problems
        self.details = details or [Problem(path, None, "", p) for p in problems]
        body = "\n".join(str(p) for p in self.details)
        super().__init__(body if details else f"{path}: " + "; ".join(problems))


# --- pilot-friendly wording ---------------------------------------------------------------

_UNIT_WORDS = re.compile(
    r"^\s*[-+]?\d+(\.\d*)?\s*(m|km|cm|mm|ft|feet|mi|nm|m/s|km/h|kmh|kph|mph|kt|kts|knots|s|sec|"
    r"min|h|ms|deg|degrees|rad|°|%)\s*$",
    re.IGNORECASE,
)
_BRANCH = re.compile(r"^(int|float|str|bool|none|literal\[.*\]|tuple\[.*\]|list\[.*\])$")
_TAGS = {"sphere", "cylinder", "polygon"}
_COMPONENTS = {
    "offsets": "[forward, right, up]",
    "vertices": "[north, east]",
    "polygon": "[north, east]",
    "velocity": "[north, east, up] m/s",
    "rally_points": "[north, east, up]",
}


def _all_field_names(model: type[BaseModel], seen: set[type] | None = None) -> set[str]:
    """Every field name anywhere in the schema, for 'did you mean' suggestions."""
    seen = seen if seen is not None else set()
    if model in seen:
        return set()
    seen.add(model)
    names: set[str] = set()
    for name, f in model.model_fields.items():
        names.add(name)
        for sub in _models_in(f.annotation):
            names |= _all_field_names(sub, seen)
    return names


def _models_in(tp: Any) -> list[type[BaseModel]]:
    out: list[type[BaseModel]] = []
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return [tp]
    for arg in getattr(tp, "__args__", ()) or ():
        out += _models_in(arg)
    meta = getattr(tp, "__metadata__", None)
    if meta is not None:
        out += _models_in(getattr(tp, "__origin__", None))
    return out


FIELD_NAMES = sorted(_all_field_names(Mission))


def _clean_loc(loc: Loc) -> Loc:
    """Drop pydantic's union-branch and tag markers so the path is what the pilot wrote."""
    out: list[str | int] = []
    for i, part in enumerate(loc):
        if isinstance(part, str):
            if part == "[key]" or _BRANCH.match(part):
                continue
            if part in _TAGS and i >= 2 and loc[0] == "obstacles" and i == 2:
                continue
        out.append(part)
    return tuple(out)


def _components(loc: Loc) -> str:
    names = [p for p in loc if isinstance(p, str)]
    last = names[-1] if names else ""
    for n in reversed(names):
        if n in _COMPONENTS:
            return _COMPONENTS[n]
    if last == "center" and "geofence" in names:
        return "[north, east]"
    if last == "center":
        return "[north, east] (cylinder) or [north, east, up] (sphere)"
    return "[north, east, up]"


def _friendly(err: ErrorDetails) -> tuple[Loc, str]:
    """(cleaned location, message a pilot understands) for one pydantic error."""
    raw_loc: Loc = tuple(err["loc"])
    loc = _clean_loc(raw_loc)
    kind = err["type"]
    ctx = err.get("ctx") or {}
    val = err.get("input")
    shown = repr(val) if not isinstance(val, dict | list) else type(val).__name__
    if kind == "extra_forbidden":
        key = str(loc[-1]) if loc else "?"
        close = difflib.get_close_matches(key, FIELD_NAMES, n=1, cutoff=0.6)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        return loc, f"unknown field {key!r}{hint}; a misspelt field would be silently ignored"
    if kind == "missing":
        if loc and isinstance(loc[-1], int):
            return loc[:-1], f"has too few numbers: write {_components(loc[:-1])}"
        return loc, "is required but missing"
    if kind in ("float_parsing", "int_parsing", "float_type", "int_type", "int_from_float"):
        if "[key]" in raw_loc:
            return loc, f"key {val!r} must be a vehicle id (a whole number)"
        if isinstance(val, str) and _UNIT_WORDS.match(val):
            return loc, (
                f"write a plain number without a unit, not {val!r}: distances and heights are "
                "metres, speeds m/s, times seconds, angles degrees"
            )
        if kind == "int_from_float":
            return loc, f"must be a whole number, got {shown}"
        return loc, f"must be a number, got {shown}"
    if kind in ("bool_parsing", "bool_type"):
        return loc, f"must be true or false, got {shown}"
    if kind in ("string_type",):
        return loc, f"must be text, got {shown}"
    bounds = {
        "greater_than": ("greater than", "gt"),
        "greater_than_equal": ("at least", "ge"),
        "less_than": ("less than", "lt"),
        "less_than_equal": ("at most", "le"),
    }
    if kind in bounds:
        word, key = bounds[kind]
        extra = ""
        names = [p for p in loc if isinstance(p, str)]
        if names and names[-1] in ("lat", "lon") and isinstance(val, int | float):
            if abs(val) > 1000:
                extra = " (give decimal degrees, not degE7)"
        return loc, f"must be {word} {ctx.get(key)}, got {shown}{extra}"
    if kind == "literal_error":
        return loc, f"must be one of {ctx.get('expected')}, got {shown}"
    if kind == "union_tag_invalid":
        return loc, (
            f"unknown obstacle type {ctx.get('tag')!r}; use one of {ctx.get('expected_tags')}"
        )
    if kind == "union_tag_not_found":
        return loc, "needs a 'type:' (sphere, cylinder or polygon)"
    if kind == "too_short":
        n = ctx.get("min_length")
        return loc, (
            f"needs at least {n} {'entry' if n == 1 else 'entries'}, got {ctx.get('actual_length')}"
        )
    if kind == "too_long":
        return loc, (
            f"has {ctx.get('actual_length')} entries, at most {ctx.get('max_length')} allowed: "
            f"{_components(loc)}"
        )
    if kind in ("tuple_type", "list_type"):
        return loc, f"must be a list like {_components(loc)}, got {shown}"
    if kind in ("model_type", "dict_type", "model_attributes_type"):
        return loc, f"must be a mapping of 'field: value' lines, got {shown}"
    if kind == "value_error":
        return loc, str(ctx.get("error", err["msg"]))
    if kind in ("finite_number",):
        return loc, f"must be a finite number, got {shown}"
    return loc, err["msg"]


def schema_problems(exc: ValidationError, path: str, lines: LineIndex) -> list[Problem]:
    """Pydantic errors -> Problems; a union field failing in every branch is said once."""
    out: list[Problem] = []
    seen: set[tuple[str, str]] = set()
    for e in exc.errors():
        loc, msg = _friendly(e)
        field = loc_to_field(loc)
        if field == "formation.leader":
            msg = f"must be the id of a mission vehicle or 'virtual', got {e.get('input')!r}"
        if (field, msg) in seen:
            continue
        seen.add((field, msg))
        out.append(Problem(path, lines.line(loc), field, msg))
    return out


# --- loading --------------------------------------------------------------------------------


def _yaml_problem(exc: yaml.YAMLError, path: str, text: str = "") -> Problem:
    line: int | None
    if isinstance(exc, yaml.reader.ReaderError):  # a character YAML refuses: no mark, a position
        line = text.count("\n", 0, exc.position) + 1
        char = exc.character if isinstance(exc.character, str) else chr(exc.character)
        return Problem(
            path,
            line,
            "",
            f"character U+{ord(char):04X} is not allowed in a YAML file ({exc.reason})",
        )
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    line = mark.line + 1 if mark is not None else None
    problem = getattr(exc, "problem", None) or str(exc)
    if isinstance(exc, yaml.constructor.ConstructorError) and "tag" in str(problem):
        found = re.search(r"'([^']+)'", str(problem))
        tag = found.group(1) if found else "?"
        tag = tag.replace("tag:yaml.org,2002:", "!!")
        return Problem(
            path,
            line,
            "",
            f"the YAML tag {tag} is not allowed: mission files are plain data (safe loading)",
        )
    context = getattr(exc, "context", None)
    text = f"{context}, {problem}" if context else problem
    return Problem(path, line, "", f"malformed YAML: {text}")


def _caps(root: yaml.Node | None, path: str, limits: Limits) -> list[Problem]:
    """Vehicle-count and duration caps, read off the node tree before anything is built."""
    if not isinstance(root, yaml.MappingNode):
        return []
    fields = {k.value: (k, v) for k, v in root.value if isinstance(k, yaml.ScalarNode)}
    out = []
    if "vehicles" in fields:
        key, node = fields["vehicles"]
        if isinstance(node, yaml.SequenceNode) and len(node.value) > limits.max_vehicles:
            out.append(
                Problem(
                    path,
                    key.start_mark.line + 1,
                    "vehicles",
                    f"{len(node.value)} vehicles, at most {limits.max_vehicles} "
                    "(one MAVLink system id 1..254 each)",
                )
            )
    if "duration" in fields:
        key, node = fields["duration"]
        try:
            duration = float(node.value) if isinstance(node, yaml.ScalarNode) else None
        except ValueError:
            duration = None  # not a number: the schema says so
        if duration is not None and duration > limits.max_duration_s:
            out.append(
                Problem(
                    path,
                    key.start_mark.line + 1,
                    "duration",
                    f"must be at most {limits.max_duration_s:g} s, got {node.value}",
                )
            )
    return out


def parse_mission(
    text: str, path: str = "<mission>", limits: Limits | None = None
) -> tuple[Mission | None, list[Problem]]:
    """Parse and schema-check mission YAML text; returns (mission or None, problems)."""
    limits = limits or Limits.from_env()
    try:
        root, build = bounded.open_document(text, limits)
        lines = LineIndex(root)
        capped = _caps(root, path, limits)
        if capped:
            return None, capped
        data = build()
    except BoundError as exc:
        return None, [Problem(path, exc.line, "", exc.message)]
    except yaml.YAMLError as exc:
        return None, [_yaml_problem(exc, path, text)]
    if not isinstance(data, dict):
        return None, [
            Problem(path, 1, "", "the file must be a YAML mapping (name:, vehicles:, ...)")
        ]
    problems = [
        Problem(path, second, loc_to_field(loc), f"is given twice (also on line {first})")
        for loc, first, second in lines.duplicate_keys()
    ]
    try:
        mission = Mission.model_validate(data)
    except ValidationError as exc:
        return None, problems + schema_problems(exc, path, lines)
    except RecursionError:  # check_events bounds nesting; this is the last line of defence
        return None, problems + [Problem(path, None, "", "nested too deeply to check")]
    return (None if problems else mission), problems


def load_mission_text(text: str, path: str = "<mission>", limits: Limits | None = None) -> Mission:
    """Like ``load_mission`` for text already in memory (tests, QGC import)."""
    mission, problems = parse_mission(text, path, limits)
    if mission is None:
        raise MissionError(path, [p.without_path() for p in problems], problems)
    return mission


def load_mission(path: str | Path, limits: Limits | None = None) -> Mission:
    """Load and schema-check a mission file; raises ``MissionError`` listing every problem.

    ``limits`` bounds the file (default ``Limits.from_env()``: 4 MB, 254 vehicles, 24 h).
    """
    p = Path(path)
    limits = limits or Limits.from_env()
    try:
        text = bounded.read_bounded(p, limits)
    except (OSError, UnicodeDecodeError, BoundError) as exc:
        if isinstance(exc, BoundError):
            why = exc.message
        elif isinstance(exc, OSError):
            why = f"cannot read file: {exc.strerror}"
        else:
            why = "cannot read file: not a UTF-8 text file"
        prob = Problem(str(p), None, "", why)
        raise MissionError(str(p), [prob.without_path()], [prob]) from None
    return load_mission_text(text, str(p), limits)
