"""`adcs fsw`: the flight software host in its own process (see tools/commands/process_cmd.py)."""
from tools.commands.process_cmd import register_fsw as register  # noqa: F401
