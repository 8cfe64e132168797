"""The Python call's overhead over pipeline::Run (issue 17), on the default scene (the procedural
teddy bear, 13 views, radial3, as BM_RunDefaultScene/0: no figures). Per call: the wall time of
visgrasp.run (option parsing, the run, the result's arrays and result.json text) against the
run's own total (result.json timing_ms.total, measured inside pipeline::Run). Medians of
--repetitions calls after one warm-up. Run by `make bench` beside the C++ benchmarks."""
import argparse
import statistics
import time

import visgrasp


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repetitions", type=int, default=7)
    ap.add_argument("--object", default="teddy")
    args = ap.parse_args()
    scene = visgrasp.render_object(args.object)
    hand = visgrasp.Hand("radial3")
    visgrasp.run(scene, hand=hand, fingers=3, no_figures=True)  # warm-up
    walls, runs = [], []
    for _ in range(args.repetitions):
        t0 = time.perf_counter()
        r = visgrasp.run(scene, hand=hand, fingers=3, no_figures=True)
        walls.append(1e3 * (time.perf_counter() - t0))
        runs.append(r.to_dict()["timing_ms"]["total"])
    overhead = [w - c for w, c in zip(walls, runs)]
    wall, run, extra = (statistics.median(x) for x in (walls, runs, overhead))
    print(f"python_overhead/{args.object}: visgrasp.run median {wall:.1f} ms, pipeline::Run "
          f"median {run:.1f} ms, overhead median {extra:.2f} ms ({100 * extra / run:.2f} %), "
          f"{args.repetitions} calls")


if __name__ == "__main__":
    main()
