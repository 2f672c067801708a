"""Mission files: schema, loading/validation, conversion to MAVLink items, QGC plans."""

from .loader import MissionError, load_mission
from .schema import Mission

__all__ = ["Mission", "MissionError", "load_mission"]
