"""controller.study.pool: worker count, one BLAS thread per worker, Ctrl-C stops every worker."""

import multiprocessing
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from threadpoolctl import threadpool_info

from controller.study.pool import default_workers, process_pool, worker_count

REPO = Path(__file__).resolve().parents[2]


def _worker_state(_):
    """What a task sees in its worker: BLAS/OpenMP threads, the thread variable, Ctrl-C handling."""
    import numpy as np

    np.ones((4, 4)) @ np.ones((4, 4))  # the BLAS library is loaded
    threads = sorted({info["num_threads"] for info in threadpool_info()})
    return threads, os.environ.get("OMP_NUM_THREADS"), signal.getsignal(signal.SIGINT) == signal.SIG_IGN, os.getpid()


def test_worker_count_is_the_request_or_the_cores_never_more_than_the_tasks():
    assert worker_count(None, 1000) == min(default_workers(), 1000)
    assert worker_count(8, 3) == 3 and worker_count(2, 3) == 2
    assert worker_count(0, 5) == 1 and worker_count(None, 0) == 1  # 1: no pool, run in this process


def test_workers_compute_with_one_thread_and_leave_ctrl_c_to_the_parent():
    with process_pool(2) as pool:
        states = list(pool.map(_worker_state, range(4)))
    for threads, omp, ignores_sigint, pid in states:
        assert threads == [1] and omp == "1" and ignores_sigint and pid != os.getpid()
    assert signal.getsignal(signal.SIGINT) is not signal.SIG_IGN  # this process still takes Ctrl-C


@pytest.mark.parametrize("interrupt", [KeyboardInterrupt, RuntimeError])
def test_ctrl_c_or_an_error_in_the_block_stops_every_worker_at_once(interrupt):
    t0 = time.monotonic()
    with pytest.raises(interrupt):
        with process_pool(2) as pool:
            pids = {pool.submit(os.getpid).result() for _ in range(4)}
            # two tasks run, the executor's call queue takes three more, the others wait in the pool
            busy = [pool.submit(time.sleep, 60) for _ in range(8)]
            while not any(f.running() for f in busy):
                time.sleep(0.01)
            raise interrupt()
    assert time.monotonic() - t0 < 30  # the sleeping tasks did not run to their end
    assert any(f.cancelled() for f in busy)  # the tasks still waiting were cancelled
    for pid in pids:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)  # terminated and reaped
    # (not multiprocessing.active_children(): when the executor's own thread reaps a worker first,
    # multiprocessing keeps listing it, a bookkeeping race; the kernel's answer above is the check)


# --- workers end with their parent: a real SIGKILL of the parent in a subprocess --------------

_PARENT = """
import os, sys, threading, time
from controller.study.pool import process_pool
if sys.argv[1] == "thread":  # a second thread: the pool forks from a forkserver
    threading.Thread(target=time.sleep, args=(600,), daemon=True).start()
with process_pool(2) as pool:
    busy = [pool.submit(time.sleep, 600) for _ in range(2)]
    while len(pool._processes) < 2 or not all(f.running() for f in busy):  # (the executor's worker table)
        time.sleep(0.01)
    print(" ".join(map(str, sorted(pool._processes))), flush=True)
    busy[0].result()
"""


def _alive(pid: int) -> bool:
    """The process exists and is not a zombie (a zombie has ended; only its exit status waits)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def _wait_gone(pids, timeout_s: float = 20.0) -> list[int]:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and any(_alive(p) for p in pids):
        time.sleep(0.05)
    return [p for p in pids if _alive(p)]


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux /proc")
@pytest.mark.parametrize("start", ["fork", "thread"])
def test_workers_end_when_their_parent_is_killed(start):
    parent = subprocess.Popen([sys.executable, "-c", _PARENT, start], stdout=subprocess.PIPE, text=True,
                              env={**os.environ, "PYTHONPATH": str(REPO)})
    try:
        pids = [int(p) for p in parent.stdout.readline().split()]
        assert len(pids) == 2 and all(_alive(p) for p in pids)
        parent.send_signal(signal.SIGKILL)
        parent.wait(10)
        assert _wait_gone(pids) == []
    finally:
        parent.kill()
        parent.wait()


def _descendants(pid: int) -> set[int]:
    """Every process below ``pid`` (from /proc: each process's parent)."""
    parents = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as fh:
                    parents[int(entry)] = int(fh.read().rsplit(")", 1)[1].split()[1])
            except (FileNotFoundError, ProcessLookupError, IndexError):
                pass
    found, todo = set(), [pid]
    while todo:
        p = todo.pop()
        kids = {c for c, pp in parents.items() if pp == p}
        todo.extend(kids - found)
        found |= kids
    return found


@pytest.mark.slow
@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux /proc")
def test_no_sweep_worker_outlives_a_sigkill_of_vcnc_sweep(tmp_path):
    """``vcnc sweep`` on two workers, killed with SIGKILL while its points run: no orphan is left."""
    prog = tmp_path / "p.mpf"
    prog.write_text("G1 X0 Y0 F3000\n" + "".join(f"X{20 * (i % 2)} Y{0.1 * i:.1f}\n" for i in range(400)))
    parent = subprocess.Popen([sys.executable, "-m", "controller.cli", "sweep", str(prog), "--workers", "2",
                               "--param", "controller.lookahead_blocks=5,10,20,40", "--out", str(tmp_path / "out")],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp_path,
                              env={**os.environ, "PYTHONPATH": str(REPO)})
    try:
        deadline, workers = time.monotonic() + 60, set()
        while time.monotonic() < deadline and len(workers) < 2 and parent.poll() is None:
            workers = _descendants(parent.pid)
            time.sleep(0.05)
        assert len(workers) >= 2, "the sweep's pool did not start"
        parent.send_signal(signal.SIGKILL)
        parent.wait(10)
        assert _wait_gone(sorted(workers)) == []
    finally:
        parent.kill()
        parent.wait()
