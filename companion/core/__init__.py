"""The bottom layer: pure pieces the product and the mock both build on.

``geometry`` (angles, polygons, prisms), ``dynamics`` (the kinematic vehicle models the mock,
the simulator and mission validation share), ``geodesy`` (local NED about a mission origin) and
``mission_item`` (MAVLink mission/fence items). No I/O, no clock, no import from above.
"""
