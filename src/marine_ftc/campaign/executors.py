"""Executors: where chunks of (run, controller) pairs run -- this process, a local process
pool or a Dask cluster.

The main process submits chunks of pairs (compact specs; the campaign itself goes to each
worker once) and gets (rows, info) back as each chunk completes.  Chunks shrink as the campaign
nears its end (guided scheduling, :func:`make_chunks`) to keep workers busy.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import threading
import time
import uuid
from collections.abc import Iterator

from marine_ftc.campaign.plan import plan_from_spec
from marine_ftc.campaign.worker import run_pairs, warm_up
from marine_ftc.errors import CampaignError, require

MAX_CHUNK = 16


# ----------------------------------------------------------------------------- chunks


def make_chunks(pairs: list, workers: int, max_chunk: int = MAX_CHUNK) -> list[list]:
    """Guided self-scheduling: chunk size = remaining / (4 workers), within [1, max_chunk]."""
    chunks, i = [], 0
    while i < len(pairs):
        size = max(1, min(max_chunk, math.ceil((len(pairs) - i) / (4 * max(workers, 1)))))
        chunks.append(pairs[i : i + size])
        i += size
    return chunks


# ----------------------------------------------------------------------------- executors

_POOL_SPEC: dict = {}


def _pool_init(spec: str, main_pid: int) -> None:
    """Process-pool worker start: ignore Ctrl-C (the main process stops the pool), load the
    campaign and the compiled kernels, and exit if the main process disappears."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watchdog():
        while True:
            time.sleep(1.0)
            try:
                os.kill(main_pid, 0)
            except ProcessLookupError:
                os._exit(1)

    threading.Thread(target=watchdog, daemon=True).start()
    _POOL_SPEC["spec"] = spec
    plan_from_spec(spec)
    warm_up(spec)


def _pool_task(pairs):
    return run_pairs(_POOL_SPEC["spec"], pairs)


class Executor:
    """Runs chunks; yields (rows, info) as they complete. ``stop()`` cancels what is left."""

    workers: int = 1

    def run(self, chunks: list[list]) -> Iterator[tuple[list[dict], dict]]:
        raise NotImplementedError

    def stop(self) -> None:
        pass


class SerialExecutor(Executor):
    """In the calling process (``--workers 0``): for debugging and tiny campaigns."""

    def __init__(self, spec: str):
        self.spec = spec

    def run(self, chunks):
        for ch in chunks:
            yield run_pairs(self.spec, ch)


class PoolExecutor(Executor):
    """A local :class:`concurrent.futures.ProcessPoolExecutor` (forkserver: workers start from
    a clean process that has imported the simulator, not from a copy of the main process)."""

    def __init__(self, spec: str, workers: int | None = None):
        self.spec = spec
        self.workers = workers or _cpu_count()
        self.pool = None

    def _new_pool(self):
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(["marine_ftc.campaign._preload"])
        return ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=ctx,
            initializer=_pool_init,
            initargs=(self.spec, os.getpid()),
        )

    def run(self, chunks):
        from concurrent.futures import FIRST_COMPLETED, wait
        from concurrent.futures.process import BrokenProcessPool

        todo = dict(enumerate(chunks))
        restarts = 0
        while todo:
            self.pool = self._new_pool()
            try:
                futures = {self.pool.submit(_pool_task, ch): j for j, ch in todo.items()}
                pending = set(futures)
                while pending:
                    done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
                    for fut in done:
                        res = fut.result()
                        del todo[futures[fut]]
                        yield res
            except BrokenProcessPool:
                # a worker died (OOM killer, a signal): restart the pool, resubmit what is left
                restarts += 1
                self._shutdown()
                if restarts > 3:
                    raise CampaignError(
                        "the process pool broke four times; stopping (finished runs are kept)"
                    ) from None
                continue
            self._shutdown(wait=True)

    def _shutdown(self, wait: bool = False) -> None:
        pool, self.pool = self.pool, None
        if pool is None:
            return
        procs = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=wait, cancel_futures=True)
        if not wait:
            for p in procs:  # running chunks are abandoned: they are not finished runs
                with contextlib.suppress(Exception):
                    p.terminate()
            for p in procs:
                with contextlib.suppress(Exception):
                    p.join(5)

    def stop(self) -> None:
        self._shutdown(wait=False)


def _load_spec(spec: str) -> str:
    return spec


class DaskExecutor(Executor):
    """A Dask distributed cluster: ``address`` (``tcp://host:port``), a ``Client``, or a
    ``LocalCluster``.  A lost worker's chunks are rerun elsewhere by the scheduler."""

    def __init__(self, spec: str, scheduler):
        Client = require("distributed", "running a campaign on a Dask cluster", "dask").Client

        self.spec = spec
        self._own = False
        if isinstance(scheduler, Client):
            self.client = scheduler
        elif isinstance(scheduler, str):
            try:
                self.client = Client(scheduler, timeout="20s")
            except OSError as exc:
                raise CampaignError(
                    f"cannot reach the Dask scheduler at {scheduler}: {exc}"
                ) from None
            self._own = True
        else:  # a cluster object
            self.client = Client(scheduler)
            self._own = True
        self.workers = max(
            1,
            sum(
                w.get("nthreads", 1)
                for w in self.client.scheduler_info().get("workers", {}).values()
            ),
        )
        self.futures = []

    def run(self, chunks):
        as_completed = require("distributed", "running a campaign on a Dask cluster", "dask").as_completed

        c = self.client
        spec_key = f"marine-ftc-spec-{uuid.uuid4().hex}"
        # a task (not scattered data): if the worker holding it dies, the scheduler recomputes it
        spec_f = c.submit(_load_spec, self.spec, key=spec_key, pure=False)
        self.futures = [
            c.submit(run_pairs, spec_f, ch, pure=False, key=f"marine-ftc-chunk-{uuid.uuid4().hex}")
            for ch in chunks
        ]
        ac = as_completed(self.futures, with_results=True, raise_errors=False)
        failures = []
        for fut, res in ac:
            if fut.status == "error":
                failures.append(res if isinstance(res, BaseException) else fut.exception())
                continue
            fut.release()
            yield res
        spec_f.release()
        if failures:
            raise CampaignError(
                f"{len(failures)} chunk(s) failed on the cluster (first: "
                f"{failures[0]!r}); finished runs are kept, rerun with --resume"
            )

    def stop(self) -> None:
        with contextlib.suppress(Exception):
            self.client.cancel(self.futures)
        self.close()

    def close(self) -> None:
        if self._own:
            with contextlib.suppress(Exception):
                self.client.close()


def _cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1
