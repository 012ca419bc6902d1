"""The ground station library: ``station.py`` (a MAVLink 2 ground link to the flight software: signing,
telemetry, parameters, commands), ``vehicle_socket.py`` (its UDP socket and the vehicle's address) and
``gds_api.py`` (a scripted ground session against a composed run)."""
