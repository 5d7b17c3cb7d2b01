"""A sweep's cases on Dask: a local cluster or a scheduler's, the chunks submitted, their rows back.

The cases are made one by one as the sweep submits them, in chunks of consecutive cases
(:func:`cosim.sweep.cases.run_chunk`, one Dask task each) sized to about ``CHUNK_SECONDS`` by the
cases' measured cost (:class:`SweepStats`), at most ``IN_FLIGHT`` = 256 cases at a time.
"""

from __future__ import annotations

import asyncio
import hashlib
import itertools
import logging
import os
import shutil
import threading
import time
from collections.abc import Callable, Container
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import dask
from distributed import Client, LocalCluster, as_completed
from distributed.comm import connect as comm_connect
from distributed.comm import parse_address
from distributed.comm.registry import get_backend

from cosim.errors import CosimError
from cosim.workdir import new_folder, remove_stale

from .cases import run_chunk
from .file import METRICS, Case, Sweep

__all__ = ["CHUNK_SECONDS", "IN_FLIGHT", "Closing", "SweepStats", "connect", "run_cases"]

IN_FLIGHT = 256  # cases submitted and not yet finished, at most


@dataclass
class SweepStats:
    """What a sweep measured of itself (filled by :func:`run_cases`).

    ``workers``: per worker (its pid, as a string), the cases it ran, the
    wall time of its chunks and of their cases' steps [s] without its first
    case, its first case's wall time and steps, its resident memory after its
    first and after its last chunk [MiB].
    """

    cluster_start: float = 0.0  # s to start the local cluster and connect (0 for --scheduler)
    units: dict[str, str] = field(default_factory=dict)  # component.variable -> unit (from the workers)
    chunks: int = 0
    retried: int = 0  # cases run again, one by one, after the worker running their chunk died
    workers: dict[str, dict[str, Any]] = field(default_factory=dict)

    def add(self, chunk: dict[str, Any]) -> None:
        """Note one finished chunk."""
        self.chunks += 1
        self.units = self.units or chunk.get("units", {})
        w = self.workers.setdefault(str(chunk["worker"]), {"cases": 0, "wall": 0.0, "steps": 0.0,
                                                           "first": None, "rss_first_mib": chunk["rss_mib"],
                                                           "rss_last_mib": chunk["rss_mib"]})
        w["cases"] += len(chunk["rows"])
        wall, steps = chunk["wall"], chunk["steps"]
        if chunk["first"] is not None:
            w["first"] = list(chunk["first"])
            wall, steps = wall - chunk["first"][0], steps - chunk["first"][1]
            w["rss_first_mib"] = chunk["rss_mib"]
        w["wall"] += wall
        w["steps"] += steps
        w["rss_last_mib"] = chunk["rss_mib"]

    def summary(self) -> dict[str, Any]:
        """For the sweep's JSON: the figures, and the ratio of the cases' wall time to their steps'."""
        wall = sum(w["wall"] for w in self.workers.values())
        steps = sum(w["steps"] for w in self.workers.values())
        return {"cluster_start_s": self.cluster_start, "chunks": self.chunks, "retried": self.retried,
                "case_wall_over_steps": wall / steps if steps > 0 else None, "workers": self.workers}


CHUNK_SECONDS = 0.5  # a chunk's cases take about this long (so a task's scheduling is a small part)
MAX_CHUNK = 64
CHUNKS_QUEUED = 3  # chunks submitted per worker and not yet finished, at most


def _chunk_size(stats: SweepStats, left: int, workers: int) -> int:
    """Cases for the next chunk: about CHUNK_SECONDS of them, by the mean wall time of the cases so far.

    One case per chunk until a case has finished (its cost unknown); never more than a share of what
    is left that keeps every worker busy to the end.
    """
    done = sum(w["cases"] - (w["first"] is not None) for w in stats.workers.values())
    wall = sum(w["wall"] for w in stats.workers.values())
    if done <= 0 or wall <= 0:
        return 1
    size = round(CHUNK_SECONDS / (wall / done))
    return max(1, min(MAX_CHUNK, size, left // (2 * max(1, workers)) or 1))


def connect(scheduler: str, timeout: float = 10.0) -> Any:
    """A Dask client of the scheduler at ``scheduler``, or a one-line error why not.

    The address is checked first (a scheme Dask knows, a host and a port);
    then a Dask handshake and an ``identity`` request, bounded as a whole by
    ``timeout`` seconds, must come back from a scheduler before the client
    connects: a port that accepts connections but never speaks Dask, or
    speaks something else, is refused instead of hanging (Dask bounds only
    the TCP connection) or failing on what it sent (a garbage frame length
    was "Unable to allocate 3.01 EiB").

    Raises
    ------
    CosimError
        (exit status 2) Naming the address and what went wrong.
    """
    label = f"--scheduler {scheduler!r}"
    if not scheduler.strip():
        msg = f"{label}: give a Dask scheduler's address, e.g. tcp://127.0.0.1:8786"
        raise CosimError(msg)
    try:
        scheme, location = parse_address(scheduler)
        get_backend(scheme).get_address_host_port(location)
    except (ValueError, TypeError) as err:
        msg = f"{label}: not a Dask scheduler's address ({err}); e.g. tcp://127.0.0.1:8786"
        raise CosimError(msg) from None

    async def identity() -> Any:
        comm = await comm_connect(scheduler, timeout=timeout)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    try:
        reply = asyncio.run(asyncio.wait_for(identity(), timeout))
    except TimeoutError:
        msg = f"{label}: no Dask scheduler answered within {timeout:g} s"
        raise CosimError(msg) from None
    except Exception as err:  # noqa: BLE001 - whatever the other end did: one line
        text = " ".join(str(err).split())[:160]
        msg = f"{label}: cannot connect to a Dask scheduler there ({type(err).__name__}: {text})"
        raise CosimError(msg) from None
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        msg = f"{label}: answers, but not as a Dask scheduler"
        raise CosimError(msg)
    try:
        return Client(scheduler, timeout=timeout)
    except (OSError, TimeoutError) as err:
        msg = f"{label}: cannot connect ({err})"
        raise CosimError(msg) from None


class Closing:
    """The closing of a sweep's Dask client and local cluster, in a thread of its own.

    The workers take a while to end: :func:`run_cases`, given a ``Closing``, starts the closing here and
    returns; the caller writes its results meanwhile, then waits for the closing (:meth:`wait`).
    """

    def __init__(self) -> None:
        self._thread: threading.Thread | None = None

    def start(self, close: Callable[[], None]) -> None:
        """Run ``close`` in a thread of its own."""
        self._thread = threading.Thread(target=close, name="closing the Dask cluster")
        self._thread.start()

    def wait(self) -> None:
        """Return once the closing started, if any, is over."""
        if self._thread is not None:
            self._thread.join()


def run_cases(sweep: Sweep, ssp_path: Path, *, scheduler: str | None = None, workers: int | None = None,
              keep_series: bool = False, progress: Callable[[int, int], None] | None = None,
              stop: Callable[[], str | None] | None = None,
              on_row: Callable[[dict[str, Any]], None] | None = None,
              skip: Container[int] = (), stats: SweepStats | None = None,
              closing: Closing | None = None) -> list[dict[str, Any]]:
    """Run every case on Dask, in chunks; the rows in case order (finished ones only, if stopped).

    The cases are made as the sweep goes and submitted in chunks of
    consecutive cases (one Dask task each, sized to about
    ``CHUNK_SECONDS`` by the cases' measured cost: :func:`_chunk_size`), at
    most ``IN_FLIGHT`` cases at a time; the sweep itself and the system
    package are sent to the workers once.  Each worker extracts the FMUs
    once and reuses its instances from case to case (:mod:`cosim.fmi.pool`).
    A worker that dies (killed, out of memory) loses nothing: Dask runs its
    chunk on another worker, and a chunk that cannot be run is run again one
    case at a time; a case that kills every worker it runs on is a row with
    status ``error`` saying so.  No row is given twice.

    Parameters
    ----------
    sweep : Sweep
        The sweep.
    ssp_path : Path
        The system package; its bytes go to every worker once.
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:8786``, checked by
        :func:`connect`); None: a local cluster of ``workers`` processes
        (default: one per core), one thread each.
    keep_series : bool
        Return each case's time series (``row["series"]``).
    progress : callable, optional
        Called with (cases done, cases) after each case.
    stop : callable, optional
        Asked after each chunk and while waiting for one (every 0.1 s); a
        reason ends the sweep with the finished rows (the others are
        cancelled).
    on_row : callable, optional
        Called with each row as its case finishes (in the order they
        finish), e.g. to write it at once; what it raises ends the sweep
        (the others cancelled) and goes to the caller.
    skip : container of int
        Cases not to run (``--resume``: those whose rows the table holds).
    stats : SweepStats, optional
        Filled with what the sweep measured of itself.
    closing : Closing, optional
        Where given, the client and the local cluster are closed in its thread (the workers take a
        while to end; the caller writes its results meanwhile and waits for it); else before this
        returns.
    """
    total = sweep.count()
    stats = stats if stats is not None else SweepStats()
    if skip and all(i in skip for i in range(total)):
        return []  # nothing left to run (--resume of a finished sweep)
    remove_stale()
    ssp = ssp_path.read_bytes()
    digest = hashlib.sha256(ssp).hexdigest()
    rows: dict[int, dict[str, Any]] = {}
    cluster = scratch = None
    started = time.perf_counter()
    client = connect(scheduler) if scheduler is not None else None
    n_workers = workers or os.cpu_count() or 1
    if client is None:
        scratch = new_folder("dask")  # the workers' scratch space
        # the workers' own logs stay quiet below CRITICAL: a case's failure is its row, and a worker still
        # sending its heartbeat while the cluster closes (after a stop or a full disk) logs an ERROR with
        # a traceback that is no failure of the sweep's
        # no statistical profiler in the workers: it samples each worker's stack every 10 ms and keeps
        # what it saw, a worker's memory growing by about 2 MB per 1000 cases (its stacks run through
        # the FMUs' own Python in per-run folders), for a profile nobody reads here
        with dask.config.set({"temporary-directory": scratch, "distributed.worker.profile.enabled": False}):
            cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1,
                                   processes=True, dashboard_address=":0", silence_logs=logging.CRITICAL,
                                   scheduler_port=0, local_directory=scratch)
        client = Client(cluster)
        stats.cluster_start = time.perf_counter() - started
    else:
        n_workers = max(1, len(client.scheduler_info().get("workers", {})))
    pending: dict[Any, list[Case]] = {}  # future -> its cases
    in_flight = 0
    try:
        shared = client.scatter(ssp, broadcast=True, hash=False)
        shared_sweep = client.scatter(sweep, broadcast=True, hash=False)
        cases = (case for case in sweep.iter_cases() if case.index not in skip)
        left = total - sum(1 for i in range(total) if i in skip) if skip else total
        retry: list[Case] = []  # the cases of a chunk that failed, to run one by one
        finished = as_completed()

        def submit() -> None:
            nonlocal in_flight, left
            # a few chunks per worker queued (each starts at once), at most IN_FLIGHT cases
            while in_flight < IN_FLIGHT and len(pending) < CHUNKS_QUEUED * n_workers:
                if retry:
                    chunk = [retry.pop(0)]
                else:
                    size = min(_chunk_size(stats, left, n_workers), IN_FLIGHT - in_flight)
                    chunk = list(itertools.islice(cases, size))
                    left -= len(chunk)
                if not chunk:
                    return
                future = client.submit(run_chunk, shared_sweep, chunk, shared, digest, keep_series,
                                       pure=False)
                pending[future] = chunk
                in_flight += len(chunk)
                finished.add(future)

        def take(future: Any) -> list[dict[str, Any]]:
            """The rows of a finished chunk; a failed chunk's cases again, one by one (or as rows)."""
            nonlocal in_flight
            chunk = pending.pop(future)
            in_flight -= len(chunk)
            try:
                done = future.result()
            except Exception as err:  # noqa: BLE001 - its worker died (KilledWorker), or Dask could not run it
                if len(chunk) > 1:
                    stats.retried += len(chunk)
                    retry.extend(chunk)
                    return []
                text = " ".join(f"{type(err).__name__}: {err}".split())[:300]
                return [{"case": chunk[0].index, **chunk[0].values, "status": "error",
                         "message": f"the worker running this case died ({text})", **dict.fromkeys(METRICS),
                         "wall_time": None, "command": sweep.command(chunk[0])}]
            stats.add(done)
            return done["rows"]

        submit()
        while pending:
            batch = finished.next_batch(block=False)
            if not batch:
                if stop is not None and stop():
                    break
                time.sleep(0.1)
                continue
            for future in batch:
                for row in take(future):
                    if row["case"] in rows:  # never twice (a chunk Dask ran again after a worker died)
                        continue
                    rows[row["case"]] = row
                    if on_row is not None:
                        on_row(row)
                    if progress is not None:
                        progress(len(rows), total - len(skip) if skip else total)
            if stop is not None and stop():
                break
            submit()
    finally:
        if pending:
            client.cancel(list(pending))

        def close() -> None:
            client.close()
            if cluster is not None:
                cluster.close()
                shutil.rmtree(scratch, ignore_errors=True)
                remove_stale()  # the workers' folders (each worker extracts the system once)

        if closing is None:
            close()
        else:  # the caller writes its results while the workers end, and waits for this before it returns
            closing.start(close)
    return [rows[i] for i in sorted(rows)]
