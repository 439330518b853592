#!/usr/bin/env python3
"""Embree 4 (through embreex) and whitted on the same rays, in one run.

    python3 -m venv scripts/.venv && scripts/.venv/bin/pip install -r scripts/requirements.txt
    cargo build --release
    scripts/.venv/bin/python scripts/compare-embree.py scenes/meshes/bunny.obj
    scripts/.venv/bin/python scripts/compare-embree.py ../shared/data/meshes/dragon_vrip.ply.gz

1. `whitted bench INPUT --export-rays DIR` writes the ray sets (primary, incoherent,
   shadow) and the triangles as .npy files.
2. Embree traces each set (closest hit, then occlusion) single-threaded, in its fast mode
   (`EmbreeScene(robust=False)`) and, for reference, its robust mode; the median of
   `--repeat` runs is kept. Each call goes through embreex's Python binding, which
   converts the arrays: that overhead is part of Embree's figure here.
3. `whitted bench INPUT --rays-dir DIR --single-only` traces the same files.
4. The ratios whitted / Embree are printed per ray set, for each whitted structure and for
   the best one, and how often the two disagree on hit or miss.
5. With `--runs N`, steps 2 and 3 are repeated N times, alternating, and every figure is
   the median of the N runs (the README's table uses `--runs 3`).
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

# NumPy's OpenBLAS keeps its worker threads spinning for a while after a BLAS call; on a
# 2-core machine that took about 4 % off the one-thread query timed next (20.2-20.5
# against 19.5-19.6 Mrays/s, bunny camera rays through `whitted.Scene.intersect`).
# Neither whitted nor Embree uses BLAS, so the figures are taken without its threads.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
from embreex import rtcore_scene as rtcs
from embreex.mesh_construction import TriangleMesh

SETS = ["primary", "incoherent", "shadow"]


def embree_rate(scene, rays, query, repeat):
    origins = np.ascontiguousarray(rays[:, 0:3])
    dirs = np.ascontiguousarray(rays[:, 4:7])
    tmax = np.ascontiguousarray(rays[:, 7])
    tmax = np.where(np.isfinite(tmax), tmax, 1e30).astype(np.float32)
    out = None
    times = []
    for _ in range(repeat + 1):
        start = time.perf_counter()
        if query == "closest":
            out = scene.run(origins, dirs, dists=tmax.copy(), output=1)
        else:
            out = scene.run(origins, dirs, dists=tmax.copy(), query="OCCLUDED")
        times.append(time.perf_counter() - start)
    times = sorted(times[1:])
    median = times[len(times) // 2]
    hits = out["primID"] >= 0 if query == "closest" else np.asarray(out) != -1
    return len(rays) / median * 1e-6, hits


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("input", help="a scene (.toml) or mesh (.obj, .ply, .gz) of triangles")
    ap.add_argument("--whitted", default=os.path.join(os.path.dirname(__file__), "..", "target", "release", "whitted"))
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--accel", default="bvh,kdtree,grid")
    ap.add_argument("--json", help="also write the comparison as JSON")
    ap.add_argument("--runs", type=int, default=1,
                    help="repeat the whole comparison (Embree's scenes rebuilt, a fresh whitted process) this many "
                         "times, alternating, and report the median of the runs for every figure")
    args = ap.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([args.whitted, "bench", args.input, "--export-rays", tmp], check=True, stderr=subprocess.DEVNULL)
        tris = np.load(os.path.join(tmp, "triangles.npy")).astype(np.float32)
        rays = {s: np.load(os.path.join(tmp, f"{s}.npy")) for s in SETS}

        embree_runs, reports, hits = [], [], {}
        for _ in range(args.runs):
            embree = {}
            for robust in (False, True):
                scene = rtcs.EmbreeScene(robust=robust)
                TriangleMesh(scene, tris)
                mode = "robust" if robust else "fast"
                for s in SETS:
                    for q in ("closest", "any"):
                        rate, h = embree_rate(scene, rays[s], q, args.repeat)
                        embree[(mode, s, q)] = rate
                        if not robust:
                            hits[(s, q)] = h
            embree_runs.append(embree)
            report_path = os.path.join(tmp, "whitted.json")
            subprocess.run(
                [args.whitted, "bench", args.input, "--rays-dir", tmp, "--single-only", "--repeat", str(args.repeat),
                 "--accel", args.accel, "--json", report_path],
                check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            with open(report_path) as f:
                reports.append(json.load(f))
        embree = {k: statistics.median(r[k] for r in embree_runs) for k in embree_runs[0]}
        report = reports[0]
        for i, r in enumerate(report["results"]):
            for j, st in enumerate(r["sets"]):
                for q in ("closest", "any"):
                    st[q]["single_thread"]["median"] = statistics.median(
                        rep["results"][i]["sets"][j][q]["single_thread"]["median"] for rep in reports)

    print(f"{args.input}: {len(tris)} triangles, single thread, median of {args.repeat} timings"
          + (f", median of {args.runs} runs" if args.runs > 1 else "") + " (Mrays/s)")
    print(f"{'rays':<11} {'query':<8} {'embree fast':>12} {'embree robust':>14} "
          + " ".join(f"{r['accel']:>9}" for r in report["results"]) + f" {'best/fast':>10} {'best/robust':>12}  hits differ")
    out = []
    for s in SETS:
        for q in ("closest", "any"):
            ours = {}
            whitted_hits = None
            for r in report["results"]:
                st = next(x for x in r["sets"] if x["rays"] == s)
                ours[r["accel"]] = st[q]["single_thread"]["median"]
                whitted_hits = st[q]["hits"]
            fast = embree[("fast", s, q)]
            best = max(ours.values())
            differ = abs(int(hits[(s, q)].sum()) - int(whitted_hits))
            print(f"{s:<11} {q:<8} {fast:>12.2f} {embree[('robust', s, q)]:>14.2f} "
                  + " ".join(f"{ours[a]:>9.2f}" for a in ours)
                  + f" {best / fast:>9.2f}x {best / embree[('robust', s, q)]:>11.2f}x  {differ}")
            out.append({"rays": s, "query": q, "count": len(rays[s]), "embree_fast": fast,
                        "embree_robust": embree[("robust", s, q)], "whitted": ours, "best_over_embree_fast": best / fast,
                        "best_over_embree_robust": best / embree[("robust", s, q)],
                        "embree_hits": int(hits[(s, q)].sum()), "whitted_hits": whitted_hits})
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"input": args.input, "triangles": len(tris), "repeat": args.repeat, "runs": args.runs,
                       "results": out}, f, indent=2)


if __name__ == "__main__":
    sys.exit(main())
