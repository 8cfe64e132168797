"""visgrasp's batch on a Dask cluster: ``visgrasp eval``'s cases, one per task.

    python3 -m visgrasp.batch --objects teddy,box --hands radial3,radial4 --out out/batch
    python3 -m visgrasp.batch --scheduler tcp://10.0.0.5:8786 --objects dev:40 ... --out DIR

Every option after the runner's own (below) is ``visgrasp eval``'s (``--kn``, ``--physics``,
``--no-oracle``, ...). Without ``--scheduler`` it starts a LocalCluster of ``--workers`` processes
on the loopback interface. Each case runs as ``visgrasp eval`` would run it and writes its
folder under --out (the workers must see that folder: on a real cluster, a shared file
system); the driver writes DIR/eval.csv and DIR/eval.md, in case order, with the code that
``visgrasp eval`` uses. A case that takes longer than ``--timeout`` seconds (it runs in a process
of its own, killed then), or whose worker dies more than ``--retries`` times, is a row that says
so. docs/python.md.
"""
import argparse
import os
import pickle
import select
import signal
import sys
import time

from . import _visgrasp


def _run_case(args, case, out_dir, timeout=None):
    """One case on a worker (module-level, so that it pickles by reference). With a timeout, in a
    forked child that is killed when the case takes longer: a thread cannot be stopped, and the
    worker must not go on spending its cores on a case whose row already says it timed out."""
    obj, hand, fingers = case
    if timeout is None or not hasattr(os, "fork"):
        return _visgrasp.eval_case(list(args), obj, hand, int(fingers), out_dir)
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: the case, its row (or error) down the pipe, no Python cleanup
        try:
            os.close(read_end)
            try:
                reply = ("row", _visgrasp.eval_case(list(args), obj, hand, int(fingers), out_dir))
            except BaseException as e:  # noqa: BLE001 (sent to the parent, raised there)
                reply = ("error", type(e).__name__, str(e))
            with os.fdopen(write_end, "wb") as f:
                f.write(pickle.dumps(reply))
        finally:
            os._exit(0)
    os.close(write_end)
    deadline = time.monotonic() + timeout
    data = b""
    with os.fdopen(read_end, "rb", buffering=0) as f:
        while True:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([f], [], [], left)[0]:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                return _failed_row(case, f"error: timed out after {timeout:g} s")
            chunk = f.read(1 << 16)
            if not chunk:
                break
            data += chunk
    _, status = os.waitpid(pid, 0)
    if not data:
        raise RuntimeError(f"the case's process died (wait status {status})")
    reply = pickle.loads(data)
    if reply[0] == "row":
        return reply[1]
    raise {"ValueError": ValueError, "OSError": OSError}.get(reply[1], RuntimeError)(reply[2])


def _failed_row(case, status):
    obj, hand, fingers = case
    # The row of a case that did not finish: error, the reason as its status.
    state = ((obj, hand, int(fingers)), True, status, 0, (0.0,) * 10,
             (0.0, 0.0, 0.0, False, 0, 0.0, False, 0.0, 0.0, 0.0, 0.0, 0.0, 0, False),
             (False, False, "", ""), 0)
    row = _visgrasp.BatchRow.__new__(_visgrasp.BatchRow)
    row.__setstate__(state)
    return row


def run_batch(eval_args, out, scheduler=None, workers=2, threads_per_worker=1, timeout=600.0,
              retries=1, progress=True):
    """Runs visgrasp eval's cases for ``eval_args`` (a list of its arguments, without --out) on
    Dask; writes out/eval.csv and out/eval.md; returns (rows, markdown)."""
    import distributed  # Debian's python3-distributed

    cases = _visgrasp.eval_cases(list(eval_args))  # bad options or hands: ValueError, no work
    os.makedirs(out, exist_ok=True)
    out = os.path.abspath(out)
    if scheduler:
        client = distributed.Client(scheduler)
        cluster = None
    else:
        cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=threads_per_worker,
                                           processes=True, host="127.0.0.1",
                                           dashboard_address=None)
        client = distributed.Client(cluster)
    try:
        futures = [client.submit(_run_case, tuple(eval_args), case, out, timeout,
                                 retries=retries, pure=False, key=f"visgrasp-case-{i}")
                   for i, case in enumerate(cases)]
        if progress and sys.stderr.isatty():
            distributed.progress(futures)
        rows = []
        # The worker stops a case at its timeout and returns a row that says so; the driver's
        # own wait (a case's timeout from when the batch starts waiting for it, and as long
        # again for the case to be scheduled) is for a worker that does not answer at all.
        deadline = time.monotonic() + 2 * timeout
        for case, fut in zip(cases, futures):
            try:
                # Each case has its own budget from when the batch started waiting for it.
                rows.append(fut.result(timeout=max(1.0, deadline - time.monotonic())))
            except distributed.TimeoutError:
                fut.cancel()
                rows.append(_failed_row(case, f"error: timed out after {timeout:g} s"))
            except distributed.KilledWorker:
                rows.append(_failed_row(case, f"error: its worker died {retries + 1} times"))
            except Exception as e:  # the case's own error (a core::Error: ValueError, OSError)
                rows.append(_failed_row(case, f"error: {e}"))
            deadline = time.monotonic() + 2 * timeout
            if progress and not sys.stderr.isatty():
                print(f"[{len(rows)}/{len(cases)}] {case[0]}, {case[1]}, {case[2]} fingers",
                      file=sys.stderr)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    csv, md = _visgrasp.batch_tables(rows)
    with open(os.path.join(out, "eval.csv"), "w") as f:
        f.write(csv)
    with open(os.path.join(out, "eval.md"), "w") as f:
        f.write(md)
    return rows, md


def main(argv=None):
    ap = argparse.ArgumentParser(
        prog="python3 -m visgrasp.batch", description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, help="output folder (eval.csv, eval.md, one per case)")
    ap.add_argument("--scheduler", help="a Dask scheduler's address (default: a LocalCluster)")
    ap.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes")
    ap.add_argument("--timeout", type=float, default=600.0,
                    help="seconds per case (600); a case over it is killed, its row says so")
    ap.add_argument("--retries", type=int, default=1, help="reruns of a case whose worker died")
    ap.add_argument("-q", "--quiet", action="store_true", help="no progress, no table")
    own, eval_args = ap.parse_known_args(argv)
    if own.workers < 1 or own.timeout <= 0 or own.retries < 0:
        ap.error("--workers >= 1, --timeout > 0 and --retries >= 0")
    try:
        _, md = run_batch(eval_args, own.out, own.scheduler, own.workers, timeout=own.timeout,
                          retries=own.retries, progress=not own.quiet)
    except (ValueError, OSError) as e:
        print(f"visgrasp.batch: error: {e}", file=sys.stderr)
        return 2
    if not own.quiet:
        print(md, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
