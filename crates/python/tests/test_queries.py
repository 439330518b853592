"""Ray queries: validation, agreement with brute force and with `whitted trace`."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

import whitted
from whitted import _arrays
from conftest import ROOT, random_rays, run_cli, same_bits

TETRA_V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=np.float64)
TETRA_F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


@pytest.mark.parametrize(
    "vertices, faces, message",
    [
        (np.zeros((4, 2)), TETRA_F, r"vertices must have shape \(n, 3\)"),
        (TETRA_V, TETRA_F[:, :2], r"faces must have shape \(n, 3\)"),
        (np.where(TETRA_V == 1, np.nan, TETRA_V), TETRA_F, "vertex 1 is not finite"),
        (TETRA_V * 1e300, TETRA_F, "vertex 1 is not finite as float32"),
        (TETRA_V, TETRA_F + 1, "face 1 uses vertex 4, but the mesh has 4 vertices"),
        (TETRA_V, TETRA_F - 1, "face 0 uses vertex -1"),
        (TETRA_V, TETRA_F + 0.5, "whole vertex indices"),
        (TETRA_V.astype(str), TETRA_F, "vertices must be an array of numbers"),
    ],
)
def test_bad_meshes_raise_value_error(vertices, faces, message):
    with pytest.raises(ValueError, match=message):
        whitted.Scene.from_mesh(vertices, faces)


def test_bad_settings_raise():
    with pytest.raises(whitted.WhittedError, match='unknown accelerator "octree"'):
        whitted.Scene.from_mesh(TETRA_V, TETRA_F, accel="octree")
    with pytest.raises(whitted.WhittedError, match="bvh.leaf_size"):
        whitted.Scene.from_mesh(TETRA_V, TETRA_F, leaf_size=0)
    with pytest.raises(ValueError, match="threads must be None or a positive integer, got 0"):
        whitted.Scene.from_mesh(TETRA_V, TETRA_F, threads=0)
    scene = whitted.Scene.from_mesh(TETRA_V, TETRA_F)
    for threads in (-1, 2.5, True):
        with pytest.raises(ValueError, match="threads must be None or a positive integer"):
            scene.occluded([0, 0, 0], [[0, 0, 1]], threads=threads)
    with pytest.raises(ValueError, match="threads must be between 1 and 4096, got 5000"):
        scene.intersect([0, 0, 0], [[0, 0, 1]], threads=5000)
    with pytest.raises(ValueError, match=r"directions must have shape \(n, 3\)"):
        scene.intersect(np.zeros((2, 3)), np.zeros((2, 4)))
    with pytest.raises(ValueError, match=r"origins must have one row per direction \(3\)"):
        scene.intersect(np.zeros((2, 3)), np.ones((3, 3)))
    with pytest.raises(ValueError, match="tfar must be a scalar or have one value per ray"):
        scene.occluded(np.zeros((3, 3)), np.ones((3, 3)), tfar=[1.0, 2.0])


@pytest.mark.parametrize("vdtype", [np.float16, np.float32, np.float64, np.int32, np.uint8])
@pytest.mark.parametrize("fdtype", [np.int8, np.uint16, np.int64, np.uint64, np.float64])
def test_any_dtype_gives_the_same_scene(vdtype, fdtype):
    reference = whitted.Scene.from_mesh(TETRA_V.astype(np.float32), TETRA_F.astype(np.uint32))
    scene = whitted.Scene.from_mesh(TETRA_V.astype(vdtype), TETRA_F.astype(fdtype))
    o, d = random_rays(500, [0.3, 0.3, 0.3], 3.0, seed=1)
    a, b = reference.intersect(o, d), scene.intersect(o, d)
    assert (a["prim"] == b["prim"]).all() and same_bits(a["t"], b["t"])
    assert (a["prim"] >= 0).sum() > 100


def test_float32_input_is_read_in_place():
    a = np.ones((10, 3), dtype=np.float32)
    assert _arrays.float32_rows(a, "a") is a
    t = np.ones(10, dtype=np.float32)
    assert _arrays.float32_column(t, "t").base is t or _arrays.float32_column(t, "t") is t
    assert _arrays.float32_rows(a.astype(np.float64), "a") is not a


def test_hits_and_misses_on_a_tetrahedron():
    scene = whitted.Scene.from_mesh(TETRA_V, TETRA_F)
    hits = scene.intersect(
        [[0.2, 0.2, -1.0], [5, 5, 5]], [[0, 0, 1], [1, 0, 0]], return_points=True, return_normals=True
    )
    assert hits["prim"].tolist() == [0, -1]
    assert hits["t"][0] == 1.0 and hits["t"][1] == np.inf
    assert hits["u"][1] == 0 and hits["v"][1] == 0
    assert np.allclose(hits["points"][0], [0.2, 0.2, 0.0])
    assert np.allclose(hits["normals"][0], [0, 0, -1])
    assert (hits["points"][1] == 0).all() and (hits["normals"][1] == 0).all()
    assert scene.occluded([0.2, 0.2, -1.0], [[0, 0, 1], [0, 0, -1]]).tolist() == [True, False]
    assert scene.occluded([0.2, 0.2, -1.0], [0, 0, 1], tfar=0.5).tolist() == [False]
    assert scene.intersect([0.2, 0.2, -1.0], [0, 0, 1], tnear=1.5)["prim"].tolist() == [3]


def test_broadcasting_matches_full_arrays():
    scene = whitted.Scene.from_mesh(TETRA_V, TETRA_F)
    rng = np.random.default_rng(3)
    d = rng.normal(size=(300, 3))
    o = np.tile([0.25, 0.25, 0.25], (300, 1))
    full = scene.intersect(o, d, np.zeros(300), np.full(300, np.inf))
    short = scene.intersect(o[0], d, 0.0, np.inf)
    for key in ("t", "u", "v", "prim"):
        assert np.array_equal(full[key], short[key])
    assert (full["prim"] >= 0).all()


@pytest.mark.parametrize("accel", ["bvh", "kdtree", "grid"])
def test_structures_agree_with_brute_force(bunny, accel):
    v, f = bunny
    centre = (v.min(0) + v.max(0)) / 2
    radius = float(np.linalg.norm(v.max(0) - v.min(0)))
    o, d = random_rays(20000, centre, radius, seed=7)
    brute = whitted.Scene.from_mesh(v, f, accel="brute")
    scene = whitted.Scene.from_mesh(v, f, accel=accel)
    a, b = brute.intersect(o, d), scene.intersect(o, d)
    assert (a["prim"] >= 0).sum() > 2000
    same = (a["prim"] == b["prim"]) | (a["t"] == b["t"])
    assert same.all()
    assert np.array_equal(brute.occluded(o, d), scene.occluded(o, d))
    assert np.array_equal(scene.occluded(o, d), b["prim"] >= 0)


def test_any_thread_count_gives_the_same_bits(bunny):
    v, f = bunny
    scene = whitted.Scene.from_mesh(v, f)
    o, d = random_rays(20000, v.mean(0), 0.3, seed=11)
    one, all_ = scene.intersect(o, d, threads=1), scene.intersect(o, d)
    two = scene.intersect(o, d, threads=2)
    for key in ("t", "u", "v"):
        assert same_bits(one[key], all_[key]) and same_bits(one[key], two[key])
    assert np.array_equal(one["prim"], all_["prim"])


def _trace(tmp_path, input_path, o, d, tnear, tfar, accel, occluded=False):
    rays = np.zeros((len(d), 8), dtype=np.float32)
    rays[:, 0:3], rays[:, 3], rays[:, 4:7], rays[:, 7] = o, tnear, d, tfar
    np.save(tmp_path / "rays.npy", rays)
    args = ["trace", input_path, "--rays", tmp_path / "rays.npy", "-o", tmp_path / "hits.npy"]
    run_cli(*args, "--accel", accel, "--quiet", *(["--occluded"] if occluded else []))
    return np.load(tmp_path / "hits.npy")


@pytest.mark.parametrize("accel", ["bvh", "kdtree", "grid", "brute"])
def test_bit_identical_to_whitted_trace(tmp_path, bunny, accel):
    path = ROOT / "scenes" / "meshes" / "bunny.obj"
    v, f = bunny
    n = 5000 if accel == "brute" else 30000
    o, d = random_rays(n, v.mean(0), 0.3, seed=5)
    o, d = o.astype(np.float32), d.astype(np.float32)
    rng = np.random.default_rng(2)
    tnear = rng.uniform(0, 0.05, n).astype(np.float32)
    tfar = np.where(rng.uniform(size=n) < 0.2, 0.9, np.inf).astype(np.float32)
    expected = _trace(tmp_path, path, o, d, tnear, tfar, accel)
    for scene in (whitted.Scene.from_mesh(v, f, accel), whitted.Scene.load(path, accel)):
        hits = scene.intersect(o, d, tnear, tfar)
        got = np.column_stack(
            [hits["t"].astype(np.float64), hits["u"], hits["v"], hits["prim"].astype(np.float64)]
        )
        assert (hits["prim"] >= 0).sum() > 1000
        assert np.array_equal(got.view(np.uint64), expected[:, :4].copy().view(np.uint64))
        assert (expected[:, 4] == -1).all()
    occluded = _trace(tmp_path, path, o, d, tnear, tfar, accel, occluded=True)
    assert np.array_equal(scene.occluded(o, d, tnear, tfar), occluded.astype(bool))


def test_scene_files_with_spheres_match_whitted_trace(tmp_path):
    path = ROOT / "scenes" / "whitted.toml"
    scene = whitted.Scene.load(path)
    assert scene.primitive_count > scene.triangle_count
    o, d = random_rays(20000, [0, 1, 0], 6.0, seed=9)
    o, d = o.astype(np.float32), d.astype(np.float32)
    expected = _trace(tmp_path, path, o, d, np.zeros(len(o)), np.full(len(o), np.inf), scene.accel)
    hits = scene.intersect(o, d)
    assert (hits["prim"] >= scene.triangle_count).sum() > 100
    assert np.array_equal(hits["t"].astype(np.float64), expected[:, 0])
    assert np.array_equal(hits["prim"], expected[:, 3].astype(np.int64))


def test_the_gil_is_released_during_queries(bunny):
    v, f = bunny
    scene = whitted.Scene.from_mesh(v, f, accel="brute")
    o, d = random_rays(10000, v.mean(0), 0.3, seed=4)
    ticks = [0]
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks[0] += 1
            time.sleep(0)

    t = threading.Thread(target=count)
    t.start()
    try:
        time.sleep(0.05)
        start, began = ticks[0], time.perf_counter()
        scene.intersect(o, d, threads=1)
        during, elapsed = ticks[0] - start, time.perf_counter() - began
    finally:
        stop.set()
        t.join()
    assert elapsed > 0.05, "the query was too quick to tell"
    # Holding the GIL, the counting thread could not have run at all during the call.
    assert during > 100


def _plane_stack(count: int, seed: int):
    """`count` squares z = 0, 1, ..., each two triangles, in a shuffled order of ids."""
    order = np.random.default_rng(seed).permutation(count)
    vertices, faces = [], []
    for i, z in enumerate(order):
        base = 4 * i
        vertices += [[-1, -1, z], [1, -1, z], [1, 1, z], [-1, 1, z]]
        faces += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    return np.array(vertices, dtype=np.float64), np.array(faces), order


@pytest.mark.parametrize("accel", ["bvh", "kdtree", "grid", "brute"])
def test_every_hit_through_a_stack_of_planes(accel):
    vertices, faces, order = _plane_stack(12, seed=1)
    scene = whitted.Scene.from_mesh(vertices, faces, accel=accel)
    rng = np.random.default_rng(8)
    xy = rng.uniform(-0.95, 0.95, size=(2000, 2))
    # Rays through the shared diagonal of each square, and along slanted paths.
    xy[:200, 1] = xy[:200, 0]
    xy[1000:] *= 0.4
    origins = np.column_stack([xy, np.full(len(xy), -0.5)])
    directions = np.tile([0.0, 0.0, 1.0], (len(xy), 1))
    directions[1000:, :2] = rng.uniform(-0.04, 0.04, size=(1000, 2))
    hits = scene.intersect_all(origins, directions)
    counts = np.bincount(hits["ray"], minlength=len(xy))
    assert (counts == 12).all(), np.unique(counts)
    assert (np.diff(hits["ray"]) >= 0).all()
    t = hits["t"].reshape(-1, 12)
    assert (np.diff(t, axis=1) > 0).all()
    # The squares come back in order of z, each once.
    z = order[hits["prim"].reshape(-1, 12) // 2]
    assert (z == np.arange(12)).all()
    capped = scene.intersect_all(origins, directions, max_hits=5)
    assert (np.bincount(capped["ray"]) == 5).all()
    assert np.array_equal(capped["prim"].reshape(-1, 5), hits["prim"].reshape(-1, 12)[:, :5])
    between = scene.intersect_all(origins[:10], [0, 0, 1], tnear=2.25, tfar=5.75)
    assert (np.bincount(between["ray"]) == 4).all()  # z = 2, 3, 4, 5


def test_intersect_into_given_arrays(bunny):
    v, f = bunny
    scene = whitted.Scene.from_mesh(v, f)
    o, d = random_rays(5000, v.mean(0), 0.3, seed=12)
    expected = scene.intersect(o, d)
    out = {
        "t": np.full(5000, 7.0, np.float32),
        "u": np.full(5000, 7.0, np.float32),
        "v": np.full(5000, 7.0, np.float32),
        "prim": np.full(5000, 7, np.int64),
    }
    assert scene.intersect(o, d, out=out) is out
    for key in ("t", "u", "v"):
        assert same_bits(out[key], expected[key])
    assert np.array_equal(out["prim"], expected["prim"])
    with pytest.raises(ValueError, match=r'out\["prim"\] must be a C-contiguous 1-D int64 array'):
        scene.intersect(o, d, out={**out, "prim": out["prim"].astype(np.int32)})
    with pytest.raises(ValueError, match=r'out\["t"\] must be a C-contiguous array of 5000 values'):
        scene.intersect(o, d, out={**out, "t": np.zeros(10, np.float32)})
    with pytest.raises(ValueError, match='"v" is missing'):
        scene.intersect(o, d, out={"t": out["t"], "u": out["u"]})
    with pytest.raises(ValueError, match="points and normals without it"):
        scene.intersect(o, d, out=out, return_points=True)


def test_result_memory_used_again_holds_no_stale_answers(bunny):
    # The result columns of a call go back to a shelf when NumPy frees them, and a later
    # call takes them from there: its answers must not show any of the old ones, and
    # arrays still alive must never be handed out again.
    v, f = bunny
    scene = whitted.Scene.from_mesh(v, f)
    n = 4096
    o, d = random_rays(n, v.mean(0), 0.3, seed=21)
    away = np.tile(v.max(0) + 10.0, (n, 1)).astype(np.float32)
    out = np.tile([1.0, 1.0, 1.0], (n, 1)).astype(np.float32)  # from `away`, every ray misses
    hits = scene.intersect(o, d)
    assert (hits["prim"] >= 0).any() and scene.occluded(o, d).any()
    kept = {k: a.copy() for k, a in hits.items()}
    held = hits["t"]  # alive: its memory must not be reused
    del hits
    for _ in range(3):  # each call frees the last one's columns and takes them again
        misses = scene.intersect(away, out)
        assert (misses["prim"] == -1).all() and (misses["t"] == np.inf).all()
        assert (misses["u"] == 0).all() and (misses["v"] == 0).all()
        assert not scene.occluded(away, out).any()
        assert misses["t"].base is not held.base
    assert same_bits(held, kept["t"])
    again = scene.intersect(o, d)
    for key in ("t", "u", "v"):
        assert same_bits(again[key], kept[key])
    assert np.array_equal(again["prim"], kept["prim"])
    assert again["t"].flags.writeable and again["t"].flags.c_contiguous
    again["t"][:] = 0  # the caller owns the array
    assert np.array_equal(scene.occluded(o, d), np.isfinite(kept["t"]))
