"""`adcs plant`: the plant, time master and bus recorder in their own process (see tools/composition/process_run.py)."""
from tools.composition.process_run import register_plant as register  # noqa: F401
