"""Launchers: the only place the product starts simulated vehicles (a backend found by name,
``simulator``; the mock registers itself as ``sitl_mock``).

``fly`` runs a whole mission (one agent per vehicle, one process; mock fleet over UDP unless
``--no-mock``), ``fly_cli`` is ``companion fly`` (with the embedded live view), ``lockstep``
runs agents against in-process mock vehicles on a manual clock (tests, campaigns).
"""
