"""Where trials run: in this process, on a local process pool, or on a Dask cluster.

Every executor has one method, :meth:`Executor.run`, that takes the trials and yields
``(trial, row)`` as each one finishes, in whatever order they finish; the campaign writes
each row down the moment it arrives. No executor retries or reorders anything itself: the
identity of a trial and the sort of the table make the order irrelevant.

- :class:`SerialExecutor`: one after the other, in this process (debugging, tiny runs).
- :class:`PoolExecutor`: a ``concurrent.futures.ProcessPoolExecutor`` of workers forked
  from a clean ``forkserver`` that has loaded the kernels once
  (:mod:`quadcbf.experiments.pool_server`; ``spawn`` where the system has no fork server),
  one per core by default.
- :class:`DaskExecutor`: ``dask.distributed`` — a scheduler address (``tcp://host:8786``) or
  an existing ``Client``. The workers must run the same quadcbf version as this process
  (checked before the first trial is sent).
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from collections.abc import Sequence
from concurrent.futures import Future
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import Any
from typing import Protocol

from quadcbf.errors import QuadcbfError
from quadcbf.experiments.plan import Trial
from quadcbf.experiments.pool_server import forks_warm
from quadcbf.experiments.pool_server import pool_context
from quadcbf.experiments.trial import base_row
from quadcbf.experiments.trial import run_trial
from quadcbf.experiments.trial import worker_version


class ExecutionError(RuntimeError):
    """The executor itself failed (a worker process died, the cluster went away): the
    trials finished so far are saved; rerunning the same command runs the rest."""


def _refuse_lost(lost: list[tuple[Trial, str]], what: str) -> None:
    """Raise :class:`ExecutionError` when trials were ``lost`` (``what`` names how, with
    ``{n}`` for their count); they get no row, so a rerun runs them."""
    if lost:
        trial, why = lost[0]
        raise ExecutionError(
            f"{what.format(n=len(lost))} (first: {trial.trial_id[:12]}, {why}); they have no row"
        )


def error_row(trial: Trial, message: str) -> dict[str, Any]:
    """The row of a trial whose execution failed outside :func:`run_trial`."""
    row = base_row(trial)
    row["status"] = "error"
    row["message"] = message
    row["quadcbf_version"] = worker_version()
    return row


class Executor(Protocol):
    """Runs trials and yields their rows as they finish."""

    name: str

    def run(self, trials: Sequence[Trial]) -> Iterator[tuple[Trial, dict[str, Any]]]:
        """Yield ``(trial, row)`` for every trial, in completion order."""
        ...

    def describe(self) -> str:
        """One line for the progress output."""
        ...


class SerialExecutor:
    """Trials one after the other in this process."""

    name = "serial"

    def run(self, trials: Sequence[Trial]) -> Iterator[tuple[Trial, dict[str, Any]]]:
        """Fly each trial in turn."""
        for t in trials:
            yield t, run_trial(t)

    def describe(self) -> str:
        """``serial``."""
        return "serial (this process)"


class PoolExecutor:
    """A local pool of worker processes (:func:`pool_context`: no state inherited from
    this one).

    A worker that dies (killed, out of memory) breaks a ``ProcessPoolExecutor`` for every
    trial in flight; the pool is then started again for the trials that have no row yet,
    up to ``restarts`` times, after which :class:`ExecutionError` is raised. A trial the
    pool cannot run at all (it cannot be pickled) gets no row, never an error row: the
    others finish, then :class:`ExecutionError` says which.
    """

    name = "pool"

    def __init__(self, workers: int | None = None, restarts: int = 3) -> None:
        n = workers if workers is not None else (os.cpu_count() or 1)
        if n < 1:
            raise QuadcbfError("--workers: must be at least 1")
        self.workers = n
        self.restarts = restarts
        #: the fork server compiles or loads the kernels once before the first worker
        #: forks, so the caller need not warm them up (:func:`pool_context`)
        self.preloads_kernels = forks_warm()

    def describe(self) -> str:
        """``local pool of N processes``."""
        return f"local process pool, {self.workers} workers"

    def run(self, trials: Sequence[Trial]) -> Iterator[tuple[Trial, dict[str, Any]]]:
        """Submit every trial; yield rows as futures complete."""
        remaining = list(trials)
        broken = 0
        lost: list[tuple[Trial, str]] = []
        while remaining:
            finished: set[str] = set()
            try:
                for t, row, failure in self._round(remaining):
                    finished.add(t.trial_id)
                    if failure is not None:
                        lost.append((t, failure))
                        continue
                    yield t, row
                remaining = []
            except BrokenProcessPool:
                broken += 1
                remaining = [t for t in remaining if t.trial_id not in finished]
                if broken > self.restarts:
                    raise ExecutionError(
                        f"worker processes died {broken} times (killed, or out of memory); "
                        f"{len(remaining)} trials did not finish"
                    ) from None
                print(f"quadcbf: note: a worker process died; restarting the pool for the "
                      f"{len(remaining)} trials left", file=sys.stderr)
        _refuse_lost(lost, "the process pool could not run {n} trials")

    def _round(
        self, trials: Sequence[Trial]
    ) -> Iterator[tuple[Trial, dict[str, Any], str | None]]:
        """Yield ``(trial, row, None)``, or ``(trial, {}, why)`` for a trial the pool
        itself failed to run (``run_trial`` never raises an ``Exception``: one from the
        future is the pool's, e.g. a trial or row that cannot be pickled)."""
        pool = ProcessPoolExecutor(max_workers=min(self.workers, len(trials)),
                                   mp_context=pool_context())
        pending: dict[Future[dict[str, Any]], Trial] = {}
        clean = False
        try:
            for t in trials:
                pending[pool.submit(run_trial, t)] = t
            # as_completed waits on every future once (a wait() per completion would walk
            # all the pending futures each time: quadratic in the trials, ~1.5 s of this
            # process's time for 1000 trials, taken from the workers' cores)
            for fut in as_completed(list(pending)):
                t = pending.pop(fut)
                exc = fut.exception()
                if isinstance(exc, BrokenProcessPool):
                    raise exc
                if exc is not None and not isinstance(exc, Exception):
                    raise exc  # KeyboardInterrupt / SystemExit in a worker
                if exc is not None:
                    yield t, {}, " ".join(f"{type(exc).__name__}: {exc}".split())[:200]
                else:
                    yield t, fut.result(), None
            clean = True
        finally:
            if clean:
                pool.shutdown(wait=True)
            else:
                # interrupted or broken: drop what has not started, stop the workers now
                for fut in pending:
                    fut.cancel()
                procs = list((getattr(pool, "_processes", None) or {}).values())
                pool.shutdown(wait=False, cancel_futures=True)
                for p in procs:
                    if p.is_alive():
                        p.terminate()
                for p in procs:
                    p.join(timeout=5)


class DaskExecutor:
    """Trials on a ``dask.distributed`` cluster (a scheduler address or a ``Client``)."""

    name = "dask"

    def __init__(self, address: str | None = None, client: Any = None,
                 timeout: float = 20.0, retries: int = 2) -> None:
        try:
            from dask.distributed import Client
        except ImportError as exc:  # pragma: no cover - dask is a dependency
            raise QuadcbfError(f"--scheduler: dask.distributed is not installed ({exc})") from None
        self._own = client is None
        self.retries = retries
        if client is None:
            if not address:
                raise QuadcbfError("--scheduler: give a scheduler address (tcp://HOST:PORT)")
            if not timeout > 0 or timeout > 86400:
                raise QuadcbfError("--scheduler-timeout: must be between 0 and 86400 seconds")
            try:
                client = Client(address, timeout=timeout)
            except (OSError, TimeoutError) as exc:
                raise QuadcbfError(f"--scheduler: cannot reach '{address}': {exc}") from None
            except (ValueError, TypeError) as exc:
                msg = " ".join(str(exc).split())
                raise QuadcbfError(
                    f"--scheduler: '{address}' is not a scheduler address (tcp://HOST:PORT): "
                    f"{msg}"
                ) from None
        self.client = client
        self.address = address or str(getattr(client.scheduler, "address", "?"))
        self._check_workers(timeout)

    def _check_workers(self, timeout: float) -> None:
        try:
            self.client.wait_for_workers(1, timeout=timeout)
        except TimeoutError:
            self.close()
            raise QuadcbfError(
                f"--scheduler: no worker joined '{self.address}' within {timeout:g} s"
            ) from None
        here = worker_version()
        versions = self.client.run(worker_version)
        wrong = {w: v for w, v in versions.items() if v != here}
        if wrong:
            self.close()
            w, v = next(iter(wrong.items()))
            raise QuadcbfError(
                f"--scheduler: worker {w} runs quadcbf {v}, this process {here}: rows from "
                "different versions must not mix (install the same version on the workers)"
            )

    def describe(self) -> str:
        """``dask cluster at ADDRESS (N workers)``."""
        n = len(self.client.scheduler_info().get("workers", {}))
        return f"dask cluster at {self.address}, {n} workers"

    def close(self) -> None:
        """Close the client if this executor opened it."""
        if self._own:
            self.client.close()

    def run(self, trials: Sequence[Trial]) -> Iterator[tuple[Trial, dict[str, Any]]]:
        """Submit every trial (keyed by its identity); yield rows as futures complete.

        :func:`run_trial` turns every failure of a flight into an error row, so a future
        that ends in error failed in the cluster (a killed worker, a lost connection):
        such a trial is submitted again up to ``retries`` times, and then left without a
        row (the rerun flies it) and reported by :class:`ExecutionError` once the other
        trials are done. A lost scheduler raises :class:`ExecutionError` at once."""
        from dask.distributed import as_completed

        if not trials:
            return
        by_key: dict[str, Trial] = {}
        attempts: dict[str, int] = {}
        futures: list[Any] = []
        lost: list[tuple[Trial, str]] = []
        clean = False
        try:
            for t in trials:
                futures.append(self._submit(t, 0, by_key))
            queue = as_completed(futures)
            for fut in queue:
                t = by_key.pop(fut.key)
                if fut.status == "finished":
                    row = fut.result()
                    fut.release()
                    yield t, row
                    continue
                why = (f"{type(fut.exception()).__name__}" if fut.status == "error"
                       else fut.status)
                fut.release()
                n = attempts.get(t.trial_id, 0) + 1
                attempts[t.trial_id] = n
                if n <= self.retries:
                    print(f"quadcbf: note: the cluster lost trial {t.trial_id[:12]} ({why}); "
                          f"submitting it again ({n}/{self.retries})", file=sys.stderr)
                    new = self._submit(t, n, by_key)
                    futures.append(new)
                    queue.add(new)
                else:
                    lost.append((t, why))
            clean = True
        except (ExecutionError, GeneratorExit, KeyboardInterrupt):
            raise
        except Exception as exc:
            msg = " ".join(str(exc).split())[:200]
            raise ExecutionError(
                f"lost the Dask cluster at {self.address} ({type(exc).__name__}: {msg})"
            ) from None
        finally:
            if not clean:
                with contextlib.suppress(Exception):
                    self.client.cancel(futures)
        _refuse_lost(lost, f"the Dask cluster lost {{n}} trials after {self.retries + 1} "
                     "attempts each")

    def _submit(self, t: Trial, attempt: int, by_key: dict[str, Trial]) -> Any:
        key = f"quadcbf-trial-{t.trial_id}" + (f"-retry{attempt}" if attempt else "")
        by_key[key] = t
        return self.client.submit(run_trial, t, key=key, pure=False, retries=0)
