"""A kinematic mock PX4 vehicle fleet that speaks MAVLink the way PX4 does.

``dynamics`` is socket-free and shared with the offline simulator (``companion.sim``).
"""
