"""The ``adcs`` command line: ``cli.py`` (the entry point and its subcommands) and one module per
subcommand (``sim.py``, ``bench.py``, ``*_cmd.py``)."""
