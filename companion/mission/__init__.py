"""Mission files: schema, loading/validation, conversion to MAVLink items, QGC plans, upload.

mission = load_mission("missions/demo.yaml")          # MissionError lists schema problems
problems = validate_mission(mission, "missions/demo.yaml")   # flight checks, with lines
items = all_vehicle_items(mission)                    # vehicle id -> VehicleItems
"""

from .items import VehicleItems, all_vehicle_items, vehicle_items
from .loader import MissionError, load_mission, load_mission_text
from .problems import Problem
from .schema import Mission
from .validate import check_file, validate_mission

__all__ = [
    "Mission",
    "MissionError",
    "Problem",
    "VehicleItems",
    "all_vehicle_items",
    "check_file",
    "load_mission",
    "load_mission_text",
    "validate_mission",
    "vehicle_items",
]
