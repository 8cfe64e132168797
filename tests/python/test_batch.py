"""The Dask batch runner against visgrasp eval on the same cases (docs/python.md)."""
import csv
import io
import os
import subprocess

import pytest

distributed = pytest.importorskip("distributed", reason="python3-distributed is not installed")

import visgrasp.batch  # noqa: E402

CLI = os.environ.get("VISGRASP_CLI", "visgrasp")
ARGS = ["--objects", "box,sphere", "--hands", "radial3", "--no-oracle"]
TIMES = {"reconstruction_ms", "plan_wall_ms", "trajectory_ms"}  # wall times differ per run


def rows(text):
    return [{k: v for k, v in r.items() if k not in TIMES} for r in csv.DictReader(io.StringIO(text))]


def test_a_two_worker_batch_gives_the_rows_of_visgrasp_eval(tmp_path):
    # gen:3 is a generated object, meshed by CGAL in each worker process as in eval's one process
    # (the same mesh whatever the process did before: issue 20).
    args = ["--objects", "box,sphere,gen:3", "--hands", "radial3", "--no-oracle"]
    subprocess.run([CLI, "-q", "eval"] + args + ["--threads", "1", "--out", str(tmp_path / "eval")],
                   check=True)
    expected = (tmp_path / "eval" / "eval.csv").read_text()
    got, md = visgrasp.batch.run_batch(args, str(tmp_path / "dask"), workers=2, progress=False)
    assert [r.name for r in got] == ["box-radial3-3", "sphere-radial3-3", "gen:3-radial3-3"]
    assert rows((tmp_path / "dask" / "eval.csv").read_text()) == rows(expected)
    assert "box" in md and (tmp_path / "dask" / "box-radial3-3" / "result.json").exists()


def test_bad_eval_options_fail_before_any_work(tmp_path):
    with pytest.raises(OSError, match=r"no_such_hand"):
        visgrasp.batch.run_batch(["--hands", "no_such_hand"], str(tmp_path / "x"), progress=False)
    assert visgrasp.batch.main(["--out", str(tmp_path / "y"), "--kn", "abc", "-q"]) == 2


def test_a_case_over_its_timeout_is_stopped(tmp_path):
    # Each case takes about half a second; 50 ms in, its process is killed: the row says so and
    # the case never writes its result (the worker does not go on with it in the background).
    import time
    got, _ = visgrasp.batch.run_batch(ARGS, str(tmp_path / "t"), workers=1, timeout=0.05,
                                      retries=0, progress=False)
    assert [r.status for r in got] == ["error: timed out after 0.05 s"] * 2
    time.sleep(2)
    assert not (tmp_path / "t" / "box-radial3-3" / "result.json").exists()
    assert not (tmp_path / "t" / "sphere-radial3-3" / "result.json").exists()
    assert "timed out" in (tmp_path / "t" / "eval.csv").read_text()
