"""`adcs plant`: the plant, time master and bus recorder in their own process (see tools/commands/process_cmd.py)."""
from tools.commands.process_cmd import register_plant as register  # noqa: F401
