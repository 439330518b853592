#!/usr/bin/env python3
"""The whitted Python package against embreex and trimesh's ray_triangle, in one run.

    python3 -m venv scripts/.venv && scripts/.venv/bin/pip install -r scripts/requirements.txt
    cargo build --release && scripts/.venv/bin/pip install ./crates/python
    scripts/.venv/bin/python scripts/bench-python.py scenes/meshes/bunny.obj \\
        ../shared/data/meshes/dragon_vrip.ply.gz

For each mesh:
1. `whitted bench INPUT --export-rays DIR` writes the ray sets (primary: 1024² camera
   rays; incoherent: 2²⁰ rays; shadow) and the triangles as .npy files.
2. `whitted.Scene.load(INPUT, accel="bvh")` traces each set with `scene.intersect` and
   `scene.occluded`, on one thread (`threads=1`) and on all cores, and with
   `scene.intersect(..., out=...)` filling given arrays on one thread; the arrays are
   C-contiguous float32, so the figure includes the whole Python call (argument
   conversion, the GIL's release, the result arrays) and nothing else.
3. embreex traces the same rays in Embree's fast mode (`EmbreeScene(robust=False)`) and
   its robust mode (the default); embreex calls Embree on the calling thread only.
4. trimesh's `ray_triangle` intersector (`intersects_first`, `intersects_any`) traces an
   evenly spread subset (`--trimesh-rays`) of the primary and incoherent rays (it cannot
   limit t, so not the shadow rays).
5. `whitted bench INPUT --rays-dir DIR --rays SET --accel bvh` times the same rays in
   Rust, just before the Python runs on that set; the Python call's overhead is the
   Python figure's shortfall against it.

Every figure is the median of `--repeat` timed runs after one untimed run.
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
import trimesh
from embreex import rtcore_scene as rtcs
from embreex.mesh_construction import TriangleMesh
from trimesh.ray.ray_triangle import RayMeshIntersector as TriangleIntersector

import whitted

SETS = ["primary", "incoherent", "shadow"]
QUERIES = ["closest", "any"]


def median_rate(n, call, repeat):
    """Million rays per second of `call()` on `n` rays: the median of `repeat` timings."""
    call()
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return n / statistics.median(times) * 1e-6


def columns(rays):
    """The C-contiguous float32 columns of an (N, 8) ray array: o, tmin, d, tmax."""
    c = lambda a: np.ascontiguousarray(a, dtype=np.float32)  # noqa: E731
    return c(rays[:, 0:3]), c(rays[:, 3]), c(rays[:, 4:7]), c(rays[:, 7])


def whitted_rates(scene, rays, repeat):
    o, tn, d, tf = columns(rays)
    out = {}
    n = len(o)
    given = {"t": np.empty(n, np.float32), "u": np.empty(n, np.float32), "v": np.empty(n, np.float32),
             "prim": np.empty(n, np.int64)}
    out[("closest", "single_out")] = median_rate(
        n, lambda: scene.intersect(o, d, tn, tf, threads=1, out=given), repeat)
    for label, threads in (("single", 1), ("all", None)):
        out[("closest", label)] = median_rate(len(o), lambda: scene.intersect(o, d, tn, tf, threads=threads), repeat)
        out[("any", label)] = median_rate(len(o), lambda: scene.occluded(o, d, tn, tf, threads=threads), repeat)
    return out


def embree_rates(tris, rays, repeat):
    o, _, d, tf = columns(rays)
    tf = np.where(np.isfinite(tf), tf, 1e30).astype(np.float32)
    out = {}
    for robust in (False, True):
        scene = rtcs.EmbreeScene(robust=robust)
        TriangleMesh(scene, tris)
        mode = "robust" if robust else "fast"
        out[("closest", mode)] = median_rate(len(o), lambda: scene.run(o, d, dists=tf.copy(), output=1), repeat)
        out[("any", mode)] = median_rate(len(o), lambda: scene.run(o, d, dists=tf.copy(), query="OCCLUDED"), repeat)
    return out


def trimesh_rates(mesh, rays, count):
    step = max(1, len(rays) // count)
    o, _, d, _ = columns(rays[::step][:count])
    o, d = o.astype(np.float64), d.astype(np.float64)
    out = {}
    for query, method in (("closest", "intersects_first"), ("any", "intersects_any")):
        intersector = TriangleIntersector(mesh)
        call = getattr(intersector, method)
        start = time.perf_counter()
        call(o, d)
        out[query] = len(o) / (time.perf_counter() - start) * 1e-6
    return out


def rust_rates(binary, path, tmp, repeat, ray_set):
    report = os.path.join(tmp, "bench.json")
    subprocess.run(
        [binary, "bench", path, "--rays-dir", tmp, "--rays", ray_set, "--accel", "bvh", "--repeat", str(repeat),
         "--json", report],
        check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with open(report) as f:
        sets = json.load(f)["results"][0]["sets"]
    return {(s["rays"], q, label): s[q][key]["median"]
            for s in sets for q in QUERIES for label, key in (("single", "single_thread"), ("all", "all_threads"))}


def bench_mesh(path, args):
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([args.whitted, "bench", path, "--export-rays", tmp], check=True, stderr=subprocess.DEVNULL)
        tris = np.load(os.path.join(tmp, "triangles.npy")).astype(np.float32)
        rays = {s: np.load(os.path.join(tmp, f"{s}.npy")) for s in SETS}
        scene = whitted.Scene.load(path, accel="bvh")
        mesh = trimesh.Trimesh(vertices=tris.reshape(-1, 3), faces=np.arange(3 * len(tris)).reshape(-1, 3),
                               process=False)
        rows = []
        for s in SETS:
            # Rust first, then Python, set by set: the two see the same load.
            rust = rust_rates(args.whitted, path, tmp, args.repeat, s)
            ours = whitted_rates(scene, rays[s], args.repeat)
            embree = embree_rates(tris, rays[s], args.repeat)
            tm = trimesh_rates(mesh, rays[s], args.trimesh_rays) if s != "shadow" else {}
            for q in QUERIES:
                rows.append({
                    "mesh": os.path.basename(path), "triangles": len(tris), "rays": s, "count": len(rays[s]),
                    "query": q,
                    "whitted_single": ours[(q, "single")], "whitted_all": ours[(q, "all")],
                    "whitted_single_out": ours.get((q, "single_out")),
                    "rust_single": rust[(s, q, "single")], "rust_all": rust[(s, q, "all")],
                    "embree_fast": embree[(q, "fast")], "embree_robust": embree[(q, "robust")],
                    "trimesh": tm.get(q),
                })
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("inputs", nargs="+", help="meshes (.obj, .ply, .gz) or scenes of triangles")
    ap.add_argument("--whitted", default=os.path.join(os.path.dirname(__file__), "..", "target", "release", "whitted"))
    ap.add_argument("--repeat", type=int, default=3, help="timed runs per figure (the median is kept)")
    ap.add_argument("--trimesh-rays", type=int, default=300, help="rays of each set given to ray_triangle (its memory grows with rays times candidate triangles: 2000 rays of the dragon took more than 24 GB)")
    ap.add_argument("--json", help="also write the figures as JSON")
    args = ap.parse_args()

    load = os.getloadavg()[0]
    rows = [r for path in args.inputs for r in bench_mesh(path, args)]
    print(f"Mrays/s (trimesh: thousand rays/s), median of {args.repeat} runs, {os.cpu_count()} cores, load average "
          f"{load:.2f} at the start, {os.getloadavg()[0]:.2f} at the end; embreex runs on one thread")
    head = (f"{'mesh':<22} {'rays':<10} {'query':<7} {'py 1T':>7} {'rust 1T':>8} {'ovh':>6} {'py all':>7} "
            f"{'rust all':>8} {'ovh':>6} {'py out':>7} {'emb fast':>8} {'emb rob':>8} {'py/fast':>7} {'trimesh k/s':>11}")
    print(head)
    for r in rows:
        tm = f"{r['trimesh'] * 1e3:11.3f}" if r["trimesh"] is not None else f"{'-':>11}"
        print(f"{r['mesh']:<22} {r['rays']:<10} {r['query']:<7} {r['whitted_single']:7.2f} {r['rust_single']:8.2f} "
              f"{1 - r['whitted_single'] / r['rust_single']:6.1%} {r['whitted_all']:7.2f} {r['rust_all']:8.2f} "
              f"{1 - r['whitted_all'] / r['rust_all']:6.1%} {r['whitted_single_out'] or float('nan'):7.2f} {r['embree_fast']:8.2f} {r['embree_robust']:8.2f} "
              f"{r['whitted_single'] / r['embree_fast']:6.2f}x {tm}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"load_average": load, "load_average_end": os.getloadavg()[0], "repeat": args.repeat,
                       "rows": rows}, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
