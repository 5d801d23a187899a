"""The local process pool's fork server: where its workers are forked from, warm.

The server is a fresh process that imports :mod:`quadcbf.experiments.preload` (the flight
chain, the compiled kernels, a warm-up flight: about 1.5 s) and then forks one worker per
request, so every worker starts with all of that done and inherits nothing from the process
that runs the campaign. ``quadcbf campaign`` and ``quadcbf sweep`` start it right after
reading their arguments, so that it boots while they load, plan and prepare the campaign,
and stop it at once if they fail before it is used.

This module imports only the standard library: the command line imports it before anything
heavy.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
from typing import Any

#: what the fork server imports before it forks the first worker
PRELOAD = "quadcbf.experiments.preload"


def forks_warm() -> bool:
    """Whether the pool's workers are forked from a fork server that loaded the kernels
    (:func:`pool_context`)."""
    return "forkserver" in multiprocessing.get_all_start_methods()


def pool_context() -> Any:
    """The multiprocessing context of the pool's workers: ``forkserver`` with
    :data:`PRELOAD` imported in the server (a fresh process, started by ``spawn``, that
    imports the flight chain and loads the kernels once; each worker is a fork of it, so it
    inherits nothing from this process and starts warm), or ``spawn`` where the system has
    no fork server."""
    if not forks_warm():
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload([PRELOAD])
    return ctx


def start_pool_server() -> None:
    """Start the pool's fork server now, without waiting for it to boot (about 1.5 s), so
    that it boots while this process does something else; otherwise the pool's first worker
    starts it and waits. Does nothing where the system has no fork server, or when the
    server already runs."""
    if forks_warm():
        from multiprocessing import forkserver

        pool_context()
        forkserver.ensure_running()


def stop_pool_server() -> None:
    """Stop the fork server this process started, without waiting for it to boot. A server
    still importing would notice only once it is done that nothing needs it, and until then
    it takes a core and holds this process's standard error open (a caller that reads that
    stream to its end, e.g. ``subprocess.run(capture_output=True)``, would wait for it).
    Does nothing when no server runs. Any worker forked from it must have been stopped."""
    from multiprocessing import forkserver

    # multiprocessing has no public way to stop its fork server: its own tests call _stop(),
    # which waits for the server to notice; the signal first makes that wait immediate
    server = getattr(forkserver, "_forkserver", None)
    pid = getattr(server, "_forkserver_pid", None)
    stop = getattr(server, "_stop", None)
    if pid is None or stop is None:
        return
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, signal.SIGTERM)
    stop()
