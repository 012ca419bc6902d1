"""Analysis and output of runs: ``wheel_analysis.py`` (step responses), ``plots.py``, ``frame_log.py``
(decoded frames of chosen ids), ``progress.py`` (run progress lines), ``outdir.py`` (output folders)."""
