"""The campaign engine: Dask distributed, a LocalCluster by default, an existing scheduler when named.

``Engine(workers=N)`` starts a LocalCluster of N worker processes (one thread each; N = the cores
by default) on 127.0.0.1, with the dashboard on a free port; its workers die with this process
(``lifeline``). ``Engine(scheduler="tcp://HOST:8786")`` connects to a running cluster instead.
``run(fn, specs, on_result)`` submits every spec and calls ``on_result(i, result)`` in the
caller's thread as each completes, so results reach the disk as they come. A task that raises, or
whose worker dies, gives ``failed(...)``; every wait is bounded (connection, per run, shutdown).
"""
from __future__ import annotations

import logging
import os
import time
import uuid
from typing import Any, Callable

from tools.campaigns import lifeline

CONNECT_TIMEOUT_S = 20.0
CLOSE_TIMEOUT_S = 20.0
POLL_S = 0.2
NO_WORKERS_TIMEOUT_S = 120.0       # an existing cluster with no worker for this long: give up


class EngineError(ValueError):
    """The cluster could not be had or was lost (one line for the user)."""


def failed(run: Any, error: str) -> dict[str, Any]:
    return {"run": run, "status": "failed", "error": error}


class Engine:
    """A Dask client on a local or existing cluster; a context manager."""

    def __init__(self, workers: int | None = None, scheduler: str | None = None, label: str = "adcs") -> None:
        if workers is not None and scheduler is not None:
            raise ValueError("--workers and --scheduler: give one (the scheduler's cluster has its own workers)")
        self.workers = workers or os.cpu_count() or 1
        self.scheduler = scheduler
        self.label = label
        self.client = None
        self.cluster = None

    @property
    def dashboard(self) -> str:
        return getattr(self.client, "dashboard_link", "") or "(no dashboard)"

    def describe(self) -> str:
        where = f"scheduler {self.scheduler}" if self.scheduler else f"LocalCluster of {self.workers} worker process(es)"
        return f"{where}, dashboard {self.dashboard}"

    def __enter__(self) -> "Engine":
        from distributed import Client, LocalCluster
        try:
            if self.scheduler:
                self.client = Client(self.scheduler, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
            else:
                os.environ[lifeline.PARENT_ENV] = str(os.getpid())
                self.cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                            host="127.0.0.1", dashboard_address="127.0.0.1:0",
                                            silence_logs=logging.ERROR, preload=["tools.campaigns.lifeline"])
                self.client = Client(self.cluster, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
        except (OSError, TimeoutError) as exc:
            self.close()
            where = self.scheduler or "a LocalCluster"
            raise EngineError(f"cannot start or reach {where}: {exc or type(exc).__name__}; expected a running "
                              "Dask scheduler (dask scheduler) at that address") from None
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Leave the cluster: cancel what is ours, close the client and (a local one) the cluster."""
        for obj in (self.client, self.cluster):
            if obj is None:
                continue
            try:
                obj.close(timeout=CLOSE_TIMEOUT_S)
            except Exception:                   # shutting down: nothing left to report to
                pass
        self.client = self.cluster = None

    def _n_workers(self) -> int:
        try:
            return len(self.client.scheduler_info(n_workers=-1)["workers"])
        except TypeError:                        # older distributed: no n_workers argument
            return len(self.client.scheduler_info()["workers"])

    def run(self, fn: Callable[[Any], Any], specs: list[Any], on_result: Callable[[int, Any], None],
            run_timeout_s: float, tick: Callable[[], None] | None = None) -> None:
        """Run ``fn(spec)`` for every spec on the cluster; ``on_result(i, result)`` as each completes."""
        if not specs:
            return
        token = uuid.uuid4().hex[:8]
        keys = [f"{self.label}-{i}-{token}" for i in range(len(specs))]
        futures = self.client.map(fn, specs, key=keys, pure=False, retries=0)
        index = {f.key: i for i, f in enumerate(futures)}
        pending = set(futures)
        started: dict[str, float] = {}
        idle_since: float | None = None
        try:
            while pending:
                now = time.monotonic()
                for f in [f for f in pending if f.done()]:
                    pending.discard(f)
                    i = index[f.key]
                    try:
                        result = f.result(timeout=CONNECT_TIMEOUT_S)
                    except Exception as exc:     # the task raised or its worker died
                        result = failed(i, f"{type(exc).__name__}: {exc}")
                    on_result(i, result)
                processing = self._processing()
                for f in pending:
                    if f.key in processing:
                        started.setdefault(f.key, now)
                for f in [f for f in pending if now - started.get(f.key, now) > run_timeout_s]:
                    pending.discard(f)
                    f.cancel()
                    on_result(index[f.key], failed(index[f.key], f"timed out after {run_timeout_s:g} s"))
                if self.client.status not in ("running", "connecting"):
                    raise EngineError(f"lost the cluster ({self.client.status}); {len(pending)} run(s) not done")
                if self.scheduler and pending:
                    if self._n_workers():
                        idle_since = None
                    elif idle_since is None:
                        idle_since = now
                    elif now - idle_since > NO_WORKERS_TIMEOUT_S:
                        raise EngineError(f"the cluster at {self.scheduler} has had no worker for "
                                          f"{NO_WORKERS_TIMEOUT_S:g} s; expected dask worker processes")
                if tick is not None:
                    tick()
                if pending:
                    time.sleep(POLL_S)
        finally:
            for f in pending:
                f.cancel()

    def _processing(self) -> set[str]:
        """Keys of tasks being run by some worker now (for the per-run time limit)."""
        try:
            info = self.client.processing()
        except Exception:
            return set()
        return {str(k) for keys in info.values() for k in keys}
