"""The local process pool of the studies (``vcnc compare``, ``vcnc sweep``, the paper study).

One place decides how many workers run, how they start and how they stop:

- **how many**: :func:`worker_count` — the number asked for, else the cores this process may
  run on (:func:`default_workers`), never more than there are tasks; 1 means "no pool, run in
  this process";
- **how they start**: :func:`pool_context` — on Linux ``fork`` while this process runs a single
  thread (a copy of this process, imports and all, in milliseconds), else ``forkserver`` (a
  thread holding a lock at the fork would leave that lock held in the child forever); ``spawn``
  elsewhere;
- **each worker** computes with one BLAS/OpenMP thread (the pool already has a worker per core:
  more threads would only compete for them): ``threadpoolctl`` limits the libraries already
  loaded, the ``OMP_NUM_THREADS``-style variables the ones a spawned worker loads later; and it
  ignores Ctrl-C, which the parent handles;
- **how they stop**: :func:`process_pool` waits for the workers when its block ends normally;
  on an exception or Ctrl-C it cancels the queued tasks and terminates the workers, so no
  process outlives the command; and on Linux every worker ends when the command ends, however
  it ends (SIGKILL included: :func:`_die_with_parent`), so no worker is ever left behind.

A task gives the same result in a worker as in this process (``tests/study`` compares the
sequential run, the pool and a Dask cluster number for number).
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import select
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from typing import Any

from threadpoolctl import threadpool_limits

#: Read by BLAS/OpenMP libraries when they load: one thread each in a worker.
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS",
                    "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")
#: Modules a forkserver imports once, before it forks the workers (the simulation stack).
PRELOAD = ("controller.simulate", "controller.compensation")
#: How long terminated workers get to exit, s.
TERMINATE_WAIT_S = 5.0
#: ``prctl`` option of Linux (``<linux/prctl.h>``): the signal a process gets when its parent dies.
PR_SET_PDEATHSIG = 1


def default_workers() -> int:
    """The number of cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def worker_count(requested: int | None, tasks: int) -> int:
    """Workers for ``tasks`` tasks: ``requested`` (default :func:`default_workers`), at most
    ``tasks``, at least 1.  1 means: run the tasks in this process, without a pool."""
    n = default_workers() if requested is None else requested
    return max(1, min(n, tasks))


def pool_context(preload: Sequence[str] = ()) -> multiprocessing.context.BaseContext:
    """How the workers start: Linux ``fork`` when it is safe, else ``forkserver``; ``spawn`` elsewhere.

    ``fork`` is safe only while this process runs a single thread.  ``ProcessPoolExecutor``
    forks every worker at the first submit, before its own threads start, so the check below
    is the whole condition.  A forkserver imports :data:`PRELOAD` and ``preload`` (module
    names) once, then forks the workers from that clean process.
    """
    if not sys.platform.startswith("linux"):
        return multiprocessing.get_context("spawn")
    if threading.active_count() == 1:
        return multiprocessing.get_context("fork")
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload([*PRELOAD, *preload])
    return ctx


def _die_with_parent(parent_pid: int) -> None:
    """Linux: end this worker when the command that made the pool (``parent_pid``) ends.

    A worker forked by the command asks the kernel to send it SIGKILL when its parent dies
    (``prctl(PR_SET_PDEATHSIG)``; the signal follows the parent *thread* that forked it: the
    thread that submits, which lives as long as the pool).  A forkserver's worker has the
    forkserver as its parent, which lives as long as any of its workers does, so it watches
    the command itself instead: a daemon thread waits on a pidfd of ``parent_pid`` and ends
    the worker when the command ends.  A parent that ended before all this ends the worker at
    once.
    """
    if not sys.platform.startswith("linux"):
        return
    if os.getppid() == parent_pid:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        if os.getppid() != parent_pid:  # the parent ended before the request
            os._exit(1)
        return
    try:
        pidfd = os.pidfd_open(parent_pid)
    except ProcessLookupError:
        os._exit(1)
    except OSError:  # no pidfd (old kernel, sandbox): the pool still stops its workers on every normal path
        return

    def watch() -> None:
        select.select([pidfd], [], [])  # readable when the process ends
        os._exit(1)

    threading.Thread(target=watch, name="vcnc-parent-watch", daemon=True).start()


def _start_worker(initializer: Callable[..., Any] | None, initargs: tuple, parent_pid: int) -> None:
    """Runs first in every worker: die with the parent, one BLAS/OpenMP thread, Ctrl-C left to
    the parent, then the caller's own initializer."""
    _die_with_parent(parent_pid)
    os.environ.update(dict.fromkeys(THREAD_VARIABLES, "1"))
    threadpool_limits(limits=1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if initializer is not None:
        initializer(*initargs)


@contextmanager
def process_pool(workers: int, *, initializer: Callable[..., Any] | None = None, initargs: tuple = (),
                 preload: Sequence[str] = ()) -> Iterator[ProcessPoolExecutor]:
    """A ``ProcessPoolExecutor`` of ``workers`` processes for a ``with`` block.

    Parameters
    ----------
    workers : int
        Number of worker processes (:func:`worker_count`).
    initializer, initargs : callable and its arguments, optional
        Run once in every worker after the thread limits (e.g. to keep data shared by all
        tasks); must be picklable (a module-level function) for a forkserver or spawn.
    preload : sequence of str
        Modules a forkserver imports once, besides :data:`PRELOAD` (the caller's own module).

    Yields
    ------
    ProcessPoolExecutor
        Submit or map the tasks inside the block.  At its normal end the pool waits for its
        workers; when the block raises (a task's error, Ctrl-C), the tasks not started are
        cancelled and the workers terminated before the exception goes on.
    """
    before = set(multiprocessing.active_children())
    pool = ProcessPoolExecutor(workers, mp_context=pool_context(preload), initializer=_start_worker,
                               initargs=(initializer, initargs, os.getpid()))
    try:
        yield pool
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        _terminate(set(multiprocessing.active_children()) - before)
        raise
    pool.shutdown(wait=True)


def _terminate(processes: set) -> None:
    """Stop the pool's worker processes (SIGTERM) and reap them."""
    for process in processes:
        process.terminate()
    for process in processes:
        process.join(TERMINATE_WAIT_S)
