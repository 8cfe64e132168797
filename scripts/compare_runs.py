#!/usr/bin/python3
# Compare two run folders (result.json without timings) or two eval folders (eval.csv without
# the timing columns, and every case's result.json).
#   scripts/compare_runs.py A B            identical, to the last digit
#   scripts/compare_runs.py A B --rtol R   numbers equal within R relative (and 1e-300 absolute),
#                                          everything else identical; the largest difference is
#                                          printed
#   scripts/compare_runs.py A B --ignore K1,K2   keys K1, K2 left out wherever they are (a field
#                                          one build adds, e.g. closed)
import json, sys, os, csv
args = [a for a in sys.argv[1:] if not a.startswith("--")]
rtol = None
if "--rtol" in sys.argv:
    rtol = float(sys.argv[sys.argv.index("--rtol") + 1])
    args = [a for a in args if a != sys.argv[sys.argv.index("--rtol") + 1]]
ignore = set()
if "--ignore" in sys.argv:
    value = sys.argv[sys.argv.index("--ignore") + 1]
    ignore = set(value.split(","))
    args = [a for a in args if a != value]
worst = [0.0, ""]
def drop(j):
    if isinstance(j, dict):
        return {k: drop(v) for k, v in j.items() if k not in ignore}
    if isinstance(j, list):
        return [drop(v) for v in j]
    return j
def strip(j):
    j.pop("timing_ms", None)
    return drop(j)
def same(x, y, where):
    if rtol is not None and isinstance(x, (int, float)) and isinstance(y, (int, float)) \
            and not isinstance(x, bool) and not isinstance(y, bool):
        d = abs(x - y) / max(abs(x), abs(y), 1e-300)
        if d > worst[0]: worst[:] = [d, where]
        return d <= rtol
    if isinstance(x, dict) and isinstance(y, dict):
        return x.keys() == y.keys() and all(same(x[k], y[k], where + "." + k) for k in x)
    if isinstance(x, list) and isinstance(y, list):
        return len(x) == len(y) and all(same(a, b, where) for a, b in zip(x, y))
    return x == y
def cmp_run(a, b):
    ja = strip(json.load(open(os.path.join(a, "result.json"))))
    jb = strip(json.load(open(os.path.join(b, "result.json"))))
    if same(ja, jb, a): return True
    for k in sorted(set(ja) | set(jb)):
        if not same(ja.get(k), jb.get(k), a + ":" + k): print("  differs:", a, k)
    return False
def cmp_eval(a, b):
    timing = {"reconstruction_ms", "plan_wall_ms", "trajectory_ms"}
    ra = [{k: v for k, v in r.items() if k not in timing} for r in csv.DictReader(open(a + "/eval.csv"))]
    rb = [{k: v for k, v in r.items() if k not in timing} for r in csv.DictReader(open(b + "/eval.csv"))]
    rows = ra == rb
    print("eval.csv rows", len(ra), len(rb), "identical except timings" if rows else "DIFFER")
    n = bad = 0
    for d in sorted(os.listdir(a)):
        if os.path.isdir(os.path.join(a, d)):
            n += 1
            if not cmp_run(os.path.join(a, d), os.path.join(b, d)): bad += 1
    how = "identical" if rtol is None else f"equal within {rtol:g} relative"
    print(f"case result.json: {n - bad} of {n} {how} except timing_ms")
    return rows and bad == 0
a, b = args[0], args[1]
ok = cmp_eval(a, b) if os.path.exists(a + "/eval.csv") else cmp_run(a, b)
if rtol is not None: print(f"largest relative difference {worst[0]:.3g} ({worst[1]})")
print("IDENTICAL" if ok and rtol is None else "EQUAL WITHIN TOLERANCE" if ok else "DIFFERENT")
sys.exit(0 if ok else 1)
