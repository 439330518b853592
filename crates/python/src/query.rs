//! The batched ray queries: closest hit, occlusion, and every hit along each ray. Each runs
//! without the GIL on a rayon pool, one ray per work item, with no Python in the loop; the
//! answers are bit-identical to `whitted trace` on the same rays, for any thread count.

use crate::errors::{guard, value_error};
use crate::pools;
use crate::rays::RayArrays;
use crate::recycle;
use crate::scene::NativeScene;
use numpy::ndarray::Array2;
use numpy::{PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyReadwriteArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use whitted_accel::{Accel, Hit, Primitive};
use whitted_geom::{Ray, Vec3};

/// Rays per work item of the every-hit query (its answers are gathered per chunk, in order).
const CHUNK: usize = 1024;

/// The hits of a chunk of rays, each with the index of its ray.
type ChunkHits = (Vec<i64>, Vec<(Hit, Ray)>);

/// Rays per work item of the closest-hit and occlusion queries, whose answers are written
/// in place.
const COLUMN_CHUNK: usize = 256;

/// A placeholder for the ray buffers.
const EMPTY_RAY: Ray = Ray::new(Vec3::ZERO, Vec3::ZERO);

/// The closest hits as columns to fill, one value per ray each: t (+∞ on a miss), u, v
/// (0 on a miss), prim (−1 on a miss), the first four columns of `whitted trace`'s (N, 5) output.
struct Columns<'a> {
    t: &'a mut [f32],
    u: &'a mut [f32],
    v: &'a mut [f32],
    prim: &'a mut [i64],
}

impl Columns<'_> {
    /// Traces the closest hits of `rays` in parallel straight into the columns.
    fn trace(self, accel: &dyn Accel, rays: &RayArrays<'_>) {
        self.t
            .par_chunks_mut(COLUMN_CHUNK)
            .zip(self.u.par_chunks_mut(COLUMN_CHUNK))
            .zip(self.v.par_chunks_mut(COLUMN_CHUNK))
            .zip(self.prim.par_chunks_mut(COLUMN_CHUNK))
            .enumerate()
            .for_each_init(
                || ([EMPTY_RAY; COLUMN_CHUNK], [None; COLUMN_CHUNK]),
                |(buf, hits), (chunk, (((t, u), v), prim))| {
                    let buf = &mut buf[..t.len()];
                    rays.fill(chunk * COLUMN_CHUNK, buf);
                    let hits = &mut hits[..buf.len()];
                    accel.closest_hits(buf, hits);
                    let columns = t.iter_mut().zip(u.iter_mut()).zip(v.iter_mut()).zip(prim.iter_mut());
                    for ((((t, u), v), prim), h) in columns.zip(hits.iter()) {
                        let h = h.unwrap_or(Hit { t: f32::INFINITY, u: 0.0, v: 0.0, prim: u32::MAX });
                        (*t, *u, *v) = (h.t, h.u, h.v);
                        *prim = if h.prim == u32::MAX { -1 } else { i64::from(h.prim) };
                    }
                },
            );
    }
}

/// The point and geometric normal of every hit of the columns (zero on a miss).
fn surfaces(
    accel: &dyn Accel,
    rays: &RayArrays<'_>,
    t: &[f32],
    u: &[f32],
    v: &[f32],
    prim: &[i64],
) -> Vec<(Vec3, Vec3)> {
    (0..rays.len())
        .into_par_iter()
        .map(|i| match u32::try_from(prim[i]) {
            Ok(p) => surface(accel, &rays.ray(i), &Hit { t: t[i], u: u[i], v: v[i], prim: p }),
            Err(_) => (Vec3::ZERO, Vec3::ZERO),
        })
        .collect()
}

/// The point of `hit` on its primitive and the primitive's unit geometric normal there
/// (the triangle's winding decides its side; zero for a triangle without area).
fn surface(accel: &dyn Accel, ray: &Ray, hit: &Hit) -> (Vec3, Vec3) {
    match accel.primitives().primitive(hit.prim) {
        Primitive::Triangle([p0, p1, p2]) => {
            let p = (1.0 - hit.u - hit.v) * p0 + hit.u * p1 + hit.v * p2;
            (p, (p1 - p0).cross(p2 - p0).normalize_or_zero())
        }
        Primitive::Sphere(s) => s.surface_point(ray, hit.t),
    }
}

/// A (n, 3) float32 array of `points`.
fn vec3_array<'py>(py: Python<'py>, points: Vec<[f32; 3]>) -> Bound<'py, PyArray2<f32>> {
    let n = points.len();
    let flat: Vec<f32> = points.into_iter().flatten().collect();
    let array = Array2::from_shape_vec((n, 3), flat).unwrap_or_else(|_| Array2::zeros((0, 3)));
    PyArray2::from_owned_array(py, array)
}

/// The closest hit of every ray, as a dict of arrays `t`, `u`, `v`, `prim`, and `points`
/// and `normals` ((n, 3); zero on a miss) when asked for.
#[pyfunction]
#[pyo3(signature = (scene, origins, directions, tnear, tfar, threads, points, normals))]
#[allow(
    clippy::too_many_arguments,
    reason = "one argument per keyword of the Python signature, which the pure-Python layer fills"
)]
pub fn intersect<'py>(
    py: Python<'py>,
    scene: &NativeScene,
    origins: PyReadonlyArray2<'py, f32>,
    directions: PyReadonlyArray2<'py, f32>,
    tnear: PyReadonlyArray1<'py, f32>,
    tfar: PyReadonlyArray1<'py, f32>,
    threads: Option<usize>,
    points: bool,
    normals: bool,
) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let rays = RayArrays::new(&origins, &directions, &tnear, &tfar)?;
        let accel = scene.accel.as_ref();
        let surfaces = points || normals;
        let n = rays.len();
        let (mut t, mut u, mut v, mut prim) =
            (recycle::take(n), recycle::take(n), recycle::take(n), recycle::take(n));
        let geo = py.detach(|| {
            pools::install(threads, || {
                Columns { t: &mut t, u: &mut u, v: &mut v, prim: &mut prim }.trace(accel, &rays);
                if surfaces { self::surfaces(accel, &rays, &t, &u, &v, &prim) } else { Vec::new() }
            })
        })?;
        let out = PyDict::new(py);
        out.set_item("t", recycle::array(py, t)?)?;
        out.set_item("u", recycle::array(py, u)?)?;
        out.set_item("v", recycle::array(py, v)?)?;
        out.set_item("prim", recycle::array(py, prim)?)?;
        if points {
            out.set_item("points", vec3_array(py, geo.iter().map(|g| g.0.to_array()).collect()))?;
        }
        if normals {
            out.set_item("normals", vec3_array(py, geo.iter().map(|g| g.1.to_array()).collect()))?;
        }
        Ok(out)
    })
}

/// The closest hit of every ray written into the caller's arrays `t`, `u`, `v` (float32)
/// and `prim` (int64), one C-contiguous value per ray each: no array is allocated.
#[pyfunction]
#[pyo3(signature = (scene, origins, directions, tnear, tfar, threads, t, u, v, prim))]
#[allow(
    clippy::too_many_arguments,
    reason = "one argument per keyword of the Python signature, which the pure-Python layer fills"
)]
pub fn intersect_into<'py>(
    py: Python<'py>,
    scene: &NativeScene,
    origins: PyReadonlyArray2<'py, f32>,
    directions: PyReadonlyArray2<'py, f32>,
    tnear: PyReadonlyArray1<'py, f32>,
    tfar: PyReadonlyArray1<'py, f32>,
    threads: Option<usize>,
    mut t: PyReadwriteArray1<'py, f32>,
    mut u: PyReadwriteArray1<'py, f32>,
    mut v: PyReadwriteArray1<'py, f32>,
    mut prim: PyReadwriteArray1<'py, i64>,
) -> PyResult<()> {
    guard(|| {
        let rays = RayArrays::new(&origins, &directions, &tnear, &tfar)?;
        let n = rays.len();
        let bad =
            |what: &str| value_error(format!("out[\"{what}\"] must be a C-contiguous array of {n} values"));
        let t = t.as_slice_mut().ok().filter(|s| s.len() == n).ok_or_else(|| bad("t"))?;
        let u = u.as_slice_mut().ok().filter(|s| s.len() == n).ok_or_else(|| bad("u"))?;
        let v = v.as_slice_mut().ok().filter(|s| s.len() == n).ok_or_else(|| bad("v"))?;
        let prim = prim.as_slice_mut().ok().filter(|s| s.len() == n).ok_or_else(|| bad("prim"))?;
        let accel = scene.accel.as_ref();
        py.detach(|| pools::install(threads, || Columns { t, u, v, prim }.trace(accel, &rays)))
    })
}

/// Whether anything is hit along every ray, as a bool array.
#[pyfunction]
#[pyo3(signature = (scene, origins, directions, tnear, tfar, threads))]
pub fn occluded<'py>(
    py: Python<'py>,
    scene: &NativeScene,
    origins: PyReadonlyArray2<'py, f32>,
    directions: PyReadonlyArray2<'py, f32>,
    tnear: PyReadonlyArray1<'py, f32>,
    tfar: PyReadonlyArray1<'py, f32>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyArray1<bool>>> {
    guard(|| {
        let rays = RayArrays::new(&origins, &directions, &tnear, &tfar)?;
        let accel = scene.accel.as_ref();
        let occ: Vec<bool> = py.detach(|| {
            pools::install(threads, || {
                let mut occ = recycle::take(rays.len());
                occ.par_chunks_mut(COLUMN_CHUNK).enumerate().for_each(|(chunk, out)| {
                    let mut buf = [EMPTY_RAY; COLUMN_CHUNK];
                    let buf = &mut buf[..out.len()];
                    rays.fill(chunk * COLUMN_CHUNK, buf);
                    accel.occluded_many(buf, out);
                });
                occ
            })
        })?;
        recycle::array(py, occ)
    })
}

/// Up to `max_hits` hits of one ray in order of t: after each hit the query goes on from
/// the next float above its t with the same origin, so no hit is met twice and none past
/// it is skipped. Triangles met at exactly the same t (one crossing through a shared edge
/// or vertex) are one hit, reported as the lowest id, as every closest-hit query does.
fn all_hits(accel: &dyn Accel, mut ray: Ray, max_hits: usize, out: &mut Vec<(Hit, Ray)>) {
    for _ in 0..max_hits {
        let Some(h) = accel.closest_hit(&ray) else { break };
        out.push((h, ray));
        if h.t >= ray.t_max {
            break;
        }
        ray.t_min = h.t.next_up();
    }
}

/// Every hit of every ray, up to `max_hits` each, grouped by ray and in order of t along
/// it: a dict of arrays `ray`, `prim`, `t`, `u`, `v` and `points` ((m, 3)).
#[pyfunction]
#[pyo3(signature = (scene, origins, directions, tnear, tfar, max_hits, threads))]
#[allow(
    clippy::too_many_arguments,
    reason = "one argument per keyword of the Python signature, which the pure-Python layer fills"
)]
pub fn intersect_all<'py>(
    py: Python<'py>,
    scene: &NativeScene,
    origins: PyReadonlyArray2<'py, f32>,
    directions: PyReadonlyArray2<'py, f32>,
    tnear: PyReadonlyArray1<'py, f32>,
    tfar: PyReadonlyArray1<'py, f32>,
    max_hits: usize,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let rays = RayArrays::new(&origins, &directions, &tnear, &tfar)?;
        let accel = scene.accel.as_ref();
        let chunks: Vec<ChunkHits> = py.detach(|| {
            pools::install(threads, || {
                (0..rays.len().div_ceil(CHUNK))
                    .into_par_iter()
                    .map(|c| {
                        let (mut index, mut hits) = (Vec::new(), Vec::new());
                        for i in c * CHUNK..((c + 1) * CHUNK).min(rays.len()) {
                            all_hits(accel, rays.ray(i), max_hits, &mut hits);
                            index.resize(hits.len(), i as i64);
                        }
                        (index, hits)
                    })
                    .collect()
            })
        })?;
        let (mut index, mut prim, mut t, mut u, mut v, mut p) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (ids, hits) in chunks {
            index.extend(ids);
            for (h, ray) in hits {
                prim.push(i64::from(h.prim));
                t.push(h.t);
                u.push(h.u);
                v.push(h.v);
                p.push(surface(accel, &ray, &h).0.to_array());
            }
        }
        let out = PyDict::new(py);
        out.set_item("ray", PyArray1::from_vec(py, index))?;
        out.set_item("prim", PyArray1::from_vec(py, prim))?;
        out.set_item("t", PyArray1::from_vec(py, t))?;
        out.set_item("u", PyArray1::from_vec(py, u))?;
        out.set_item("v", PyArray1::from_vec(py, v))?;
        out.set_item("points", vec3_array(py, p))?;
        Ok(out)
    })
}
