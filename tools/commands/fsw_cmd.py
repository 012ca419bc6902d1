"""`adcs fsw`: the flight software host in its own process (see tools/composition/process_run.py)."""
from tools.composition.process_run import register_fsw as register  # noqa: F401
