"""The ground station library: ``station.py`` (a MAVLink 2 ground link to the flight software: signing,
telemetry, parameters, commands) and ``gds_api.py`` (a scripted ground session against a composed run)."""
