"""``companion watch``: the operator's live view of a formation, and fleet-wide Hold/Land/RTL.

A GCS-side process: it listens on a GCS link (``gcs.py``) and/or the swarm bus (``swarm.py``),
or plays recorded .tlog files (``replay.py``), folds every message into one ``FleetModel``
(``model.py``), and serves one page (``server.py`` + ``static/``) that a WebSocket updates at
10 Hz. It sends no GCS HEARTBEAT unless asked (see docs/watch.md for PX4's NAV_DLL_ACT trap).
"""
