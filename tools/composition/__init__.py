"""Composition: the only place flight software and plant meet. ``system.py`` is the one run loop
(hosts on named buses, the time master, the bus recorder, fault hooks); ``plant_system.py`` (the plant
host, optionally the flight host) and ``wheel_system.py`` (the wheel slice) are built on it;
``flight_system.py`` builds the flight nodes; ``mission_run.py`` and ``sensors_run.py`` run them in
one process; `adcs fsw` and `adcs plant` (tools/commands/process_cmd.py) run each side in its own."""
