"""Composition: the only place flight software and plant meet. ``system.py`` is the one run loop
(hosts on named buses, the time master, the bus recorder, fault hooks); ``plant_system.py`` (the plant
host, optionally the flight host) and ``wheel_system.py`` (the wheel slice) are built on it;
``flight_system.py`` builds the flight nodes; ``mission_run.py``, ``sensors_run.py`` and
``process_run.py`` run them (one process, or each side in its own)."""
