"""Companion-computer autonomy stack for PX4 drone formations.

Data flows one way, and the sub-packages are named after the stages:
``link`` (MAVLink bytes) -> ``vehicle`` (vehicle state and control) ->
``guidance`` (pure numpy laws) -> ``safety`` (limits) -> ``agent`` (setpoints back to the link).
``mission`` holds the mission schema, ``sim`` the lockstep simulator, ``deploy`` the renderer
for companion-computer bundles.
"""

__version__ = "0.1.0"
