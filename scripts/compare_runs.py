#!/usr/bin/python3
# Compare two run folders (result.json without timings) or two eval folders (eval.csv without
# the timing columns, and every case's result.json).
import json, sys, os, csv
def strip(j):
    j.pop("timing_ms", None)
    return j
def cmp_run(a, b):
    ja = strip(json.load(open(os.path.join(a, "result.json"))))
    jb = strip(json.load(open(os.path.join(b, "result.json"))))
    if ja == jb: return True
    for k in sorted(set(ja) | set(jb)):
        if ja.get(k) != jb.get(k): print("  differs:", a, k)
    return False
def cmp_eval(a, b):
    timing = {"reconstruction_ms", "plan_wall_ms", "trajectory_ms"}
    ra = [{k: v for k, v in r.items() if k not in timing} for r in csv.DictReader(open(a + "/eval.csv"))]
    rb = [{k: v for k, v in r.items() if k not in timing} for r in csv.DictReader(open(b + "/eval.csv"))]
    same = ra == rb
    print("eval.csv rows", len(ra), len(rb), "identical except timings" if same else "DIFFER")
    n = bad = 0
    for d in sorted(os.listdir(a)):
        if os.path.isdir(os.path.join(a, d)):
            n += 1
            if not cmp_run(os.path.join(a, d), os.path.join(b, d)): bad += 1
    print(f"case result.json: {n - bad} of {n} identical except timing_ms")
    return same and bad == 0
a, b = sys.argv[1], sys.argv[2]
ok = cmp_eval(a, b) if os.path.exists(a + "/eval.csv") else cmp_run(a, b)
print("IDENTICAL" if ok else "DIFFERENT")
sys.exit(0 if ok else 1)
