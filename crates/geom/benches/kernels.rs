//! The intersection kernels, one call at a time over a batch of seeded inputs.
#![allow(missing_docs, reason = "criterion's macros")]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use whitted_geom::triangle::{moller_trumbore, watertight};
use whitted_geom::{Aabb, BoxRay, Ray, Sphere, Triangle4, Vec3, WatertightRay};

/// SplitMix64 for reproducible inputs.
fn values(n: usize, seed: u64) -> Vec<f32> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
        })
        .collect()
}

const N: usize = 1024;

fn rays() -> Vec<Ray> {
    let v = values(6 * N, 1);
    v.chunks(6)
        .map(|c| {
            Ray::new(
                Vec3::new(c[0], c[1], c[2]) * 4.0,
                Vec3::new(c[3], c[4], c[5]) - Vec3::new(c[0], c[1], c[2]),
            )
        })
        .collect()
}

fn triangles() -> Vec<[Vec3; 3]> {
    let v = values(9 * N, 2);
    v.chunks(9)
        .map(|c| [Vec3::new(c[0], c[1], c[2]), Vec3::new(c[3], c[4], c[5]), Vec3::new(c[6], c[7], c[8])])
        .collect()
}

fn kernels(c: &mut Criterion) {
    let rays = rays();
    let tris = triangles();
    let boxes: Vec<Aabb> = tris.iter().map(|t| Aabb::from_points(*t)).collect();
    let spheres: Vec<Sphere> = tris.iter().map(|t| Sphere::new(t[0], 0.3)).collect();
    let box_rays: Vec<BoxRay> = rays.iter().map(BoxRay::new).collect();
    let wt_rays: Vec<WatertightRay> = rays.iter().map(WatertightRay::new).collect();
    let tri4: Vec<Triangle4> = tris.chunks(4).map(Triangle4::new).collect();

    let mut g = c.benchmark_group("kernels");
    g.throughput(Throughput::Elements(N as u64));
    g.bench_function("ray_box_slabs", |b| {
        b.iter(|| {
            box_rays
                .iter()
                .zip(&boxes)
                .filter(|(r, bx)| r.hit_interval(black_box(bx), f32::INFINITY).is_some())
                .count()
        })
    });
    g.bench_function("ray_box_slabs_scalar", |b| {
        b.iter(|| {
            box_rays
                .iter()
                .zip(&boxes)
                .filter(|(r, bx)| r.hit_interval_scalar(black_box(bx), f32::INFINITY).is_some())
                .count()
        })
    });
    g.bench_function("ray_sphere", |b| {
        b.iter(|| {
            rays.iter()
                .zip(&spheres)
                .filter(|(r, s)| black_box(s).intersect(r, f32::INFINITY).is_some())
                .count()
        })
    });
    g.bench_function("moller_trumbore", |b| {
        b.iter(|| {
            rays.iter()
                .zip(&tris)
                .filter(|(r, t)| moller_trumbore(r, t[0], t[1], t[2], f32::INFINITY).is_some())
                .count()
        })
    });
    g.bench_function("watertight_prepared", |b| {
        b.iter(|| {
            wt_rays
                .iter()
                .zip(&tris)
                .filter(|(r, t)| r.intersect(t[0], t[1], t[2], f32::INFINITY).is_some())
                .count()
        })
    });
    g.bench_function("watertight_with_setup", |b| {
        b.iter(|| {
            rays.iter()
                .zip(&tris)
                .filter(|(r, t)| watertight(r, t[0], t[1], t[2], f32::INFINITY).is_some())
                .count()
        })
    });
    g.bench_function("watertight4_per_triangle", |b| {
        b.iter(|| {
            wt_rays
                .iter()
                .zip(tri4.iter().cycle())
                .map(|(r, t)| r.intersect4(black_box(t), f32::INFINITY).0.count_ones())
                .sum::<u32>()
                / 4
        })
    });
    g.finish();
}

criterion_group!(benches, kernels);
criterion_main!(benches);
