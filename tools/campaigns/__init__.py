"""Monte Carlo campaigns (``adcs montecarlo``) and the Dask engine ``adcs faults`` shares.

Modules, one job each: ``params`` (scenario parameters by path), ``distributions`` (parse, check,
draw), ``campaign`` (campaign files, the default campaign, per-run seeds and draws), ``metrics``
(summary -> flat metrics, requirements), ``task`` (one run, on a worker), ``lifeline`` (workers die
with their parent), ``engine`` (Dask cluster, streaming results), ``store`` (runs.csv journal,
resume, runs.parquet), ``stats`` (percentiles, intervals, rank correlations), ``report``
(stats.json, report.md, plots), ``progress`` (done, failed, rate, ETA).
"""
