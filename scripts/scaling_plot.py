#!/usr/bin/python3
# The reconstruction's time and accuracy against the number of surface points n_s and the number
# of views, on the procedural teddy (docs/benchmarks.md, "Scaling"):
#   scripts/scaling_plot.py [VISGRASP] [OUT.svg]
# runs `visgrasp reconstruct --object teddy` (no dense hull) three times per setting, takes the
# median of result.json's timing_ms.reconstruction and the true-surface figures of the first
# run (the reconstruction is deterministic), prints a markdown table and writes an SVG of the
# two plots. Default: build/release/bin/visgrasp, docs/scaling.svg.
import json, os, statistics, subprocess, sys, tempfile

exe = sys.argv[1] if len(sys.argv) > 1 else "build/release/bin/visgrasp"
out_svg = sys.argv[2] if len(sys.argv) > 2 else "docs/scaling.svg"
POINTS = [500, 1000, 1500, 2500, 4000, 6000]
VIEWS = [4, 6, 9, 13, 20, 32]


def reconstruct(points, views):
    times, first = [], None
    for _ in range(3):
        with tempfile.TemporaryDirectory() as d:
            subprocess.run([exe, "reconstruct", "--object", "teddy", "--points", str(points),
                            "--num-views", str(views), "--no-dense-hull", "--out", d],
                           check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            r = json.load(open(os.path.join(d, "result.json")))
            times.append(r["timing_ms"]["reconstruction"])
            if first is None: first = r
    t = first["evaluation"]["reconstruction"]["true_surface"]
    return {"points": first["reconstruction"]["points"], "steps": first["reconstruction"]["steps"],
            "ms": statistics.median(times), "mean_mm": t["mean_mm"], "coverage": t["coverage"]}


def panel(x0, title, xs, ys, xlabel, ylabel, ys2=None, ylabel2=None):
    # One plot of 340 x 220 px at x offset x0: ys (blue, left axis), ys2 (orange, right axis).
    w, h, left, top = 340, 220, 60, 30
    def sx(v): return x0 + left + (v - min(xs)) / (max(xs) - min(xs)) * w
    def axis(vals):
        lo, hi = 0.0, max(vals) * 1.1
        return lambda v: top + h - (v - lo) / (hi - lo) * h, hi
    sy, hi = axis(ys)
    s = [f'<text x="{x0 + left + w / 2}" y="18" text-anchor="middle" font-weight="bold">{title}</text>',
         f'<rect x="{x0 + left}" y="{top}" width="{w}" height="{h}" fill="none" stroke="#888"/>',
         f'<text x="{x0 + left + w / 2}" y="{top + h + 36}" text-anchor="middle">{xlabel}</text>',
         f'<text x="{x0 + 14}" y="{top + h / 2}" text-anchor="middle" fill="#1f77b4" '
         f'transform="rotate(-90 {x0 + 14} {top + h / 2})">{ylabel}</text>']
    for v in xs:
        s.append(f'<text x="{sx(v)}" y="{top + h + 16}" text-anchor="middle" font-size="11">{v}</text>')
    for k in range(5):
        v = hi * k / 4
        s.append(f'<text x="{x0 + left - 4}" y="{sy(v) + 4}" text-anchor="end" font-size="11" '
                 f'fill="#1f77b4">{v:.3g}</text>')
    pts = " ".join(f"{sx(a)},{sy(b)}" for a, b in zip(xs, ys))
    s.append(f'<polyline points="{pts}" fill="none" stroke="#1f77b4" stroke-width="2"/>')
    s += [f'<circle cx="{sx(a)}" cy="{sy(b)}" r="3" fill="#1f77b4"/>' for a, b in zip(xs, ys)]
    if ys2 is not None:
        sy2, hi2 = axis(ys2)
        for k in range(5):
            v = hi2 * k / 4
            s.append(f'<text x="{x0 + left + w + 4}" y="{sy2(v) + 4}" font-size="11" '
                     f'fill="#ff7f0e">{v:.3g}</text>')
        pts = " ".join(f"{sx(a)},{sy2(b)}" for a, b in zip(xs, ys2))
        s.append(f'<polyline points="{pts}" fill="none" stroke="#ff7f0e" stroke-width="2" '
                 f'stroke-dasharray="5,3"/>')
        s.append(f'<text x="{x0 + left + w + 44}" y="{top + h / 2}" text-anchor="middle" '
                 f'fill="#ff7f0e" transform="rotate(90 {x0 + left + w + 44} {top + h / 2})">'
                 f'{ylabel2}</text>')
    return s


by_points = [reconstruct(n, 13) for n in POINTS]
by_views = [reconstruct(1500, v) for v in VIEWS]
print("| n_s asked | points | steps | reconstruction (ms) | true surface mean (mm) | coverage |")
print("|---|---|---|---|---|---|")
for n, r in zip(POINTS, by_points):
    print(f"| {n} | {r['points']} | {r['steps']} | {r['ms']:.1f} | {r['mean_mm']:.2f} | {r['coverage']:.3f} |")
print()
print("| views | points | steps | reconstruction (ms) | true surface mean (mm) | coverage |")
print("|---|---|---|---|---|---|")
for v, r in zip(VIEWS, by_views):
    print(f"| {v} | {r['points']} | {r['steps']} | {r['ms']:.1f} | {r['mean_mm']:.2f} | {r['coverage']:.3f} |")
svg = ['<svg xmlns="http://www.w3.org/2000/svg" width="1000" height="300" font-family="sans-serif" '
       'font-size="13"><rect width="100%" height="100%" fill="white"/>']
svg += panel(0, "13 views: time and accuracy against n_s", [r["points"] for r in by_points],
             [r["ms"] for r in by_points], "surface points n_s", "reconstruction (ms)",
             [r["coverage"] for r in by_points], "true surface covered (3 px)")
svg += panel(500, "n_s 1446: time and accuracy against views", VIEWS, [r["ms"] for r in by_views],
             "views", "reconstruction (ms)", [r["mean_mm"] for r in by_views],
             "true surface mean (mm)")
svg.append("</svg>")
open(out_svg, "w").write("\n".join(svg) + "\n")
print(f"\nwrote {out_svg}")
