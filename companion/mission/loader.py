"""Load a mission YAML safely and report every schema error at once."""

from __future__ import annotations

from pathlib import Path

import yaml
from pydantic import ValidationError

from .schema import Mission


class MissionError(ValueError):
    """A mission file that cannot be flown; ``problems`` lists each as 'where: what'."""

    def __init__(self, path: str, problems: list[str]) -> None:
        self.path = path
        self.problems = problems
        super().__init__(f"{path}: " + "; ".join(problems))


def load_mission(path: str | Path) -> Mission:
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise MissionError(str(p), [f"cannot read file: {exc.strerror}"]) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise MissionError(str(p), [f"malformed YAML: {exc}"]) from None
    if not isinstance(data, dict):
        raise MissionError(str(p), ["the file must be a YAML mapping (name:, vehicles:, ...)"])
    try:
        return Mission.model_validate(data)
    except ValidationError as exc:
        raise MissionError(
            str(p),
            [f"{'.'.join(str(x) for x in e['loc'])}: {e['msg']}" for e in exc.errors()],
        ) from None
