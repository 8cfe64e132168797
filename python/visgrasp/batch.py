"""visgrasp's batch on a Dask cluster: ``visgrasp eval``'s cases, one per task.

    python3 -m visgrasp.batch --objects teddy,box --hands radial3,radial4 --out out/batch
    python3 -m visgrasp.batch --scheduler tcp://10.0.0.5:8786 --objects dev:40 ... --out DIR

Every option after the runner's own (below) is ``visgrasp eval``'s (``--kn``, ``--physics``,
``--no-oracle``, ...). Without ``--scheduler`` it starts a LocalCluster of ``--workers`` processes
on the loopback interface. Each case runs as ``visgrasp eval`` would run it and writes its
folder under --out (the workers must see that folder: on a real cluster, a shared file
system); the driver writes DIR/eval.csv and DIR/eval.md, in case order, with the code that
``visgrasp eval`` uses. A case that takes longer than ``--timeout`` seconds, or whose worker
dies more than ``--retries`` times, is a row that says so. docs/python.md.
"""
import argparse
import os
import sys
import time

from . import _visgrasp


def _run_case(args, case, out_dir):
    """One case on a worker (module-level, so that it pickles by reference)."""
    obj, hand, fingers = case
    return _visgrasp.eval_case(list(args), obj, hand, int(fingers), out_dir)


def _failed_row(case, status):
    obj, hand, fingers = case
    # The row of a case that did not finish: error, the reason as its status.
    state = ((obj, hand, int(fingers)), True, status, 0, (0.0,) * 10,
             (0.0, 0.0, 0.0, False, 0, 0.0, False, 0.0, 0.0, 0.0, 0.0, 0.0, 0),
             (False, False, "", ""))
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
        futures = [client.submit(_run_case, tuple(eval_args), case, out, retries=retries,
                                 pure=False, key=f"visgrasp-case-{i}")
                   for i, case in enumerate(cases)]
        if progress and sys.stderr.isatty():
            distributed.progress(futures)
        rows = []
        deadline = time.monotonic() + timeout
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
            deadline = time.monotonic() + timeout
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
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per case")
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
