//! Each structure's queries on the teapot, and the same queries with traversal counters,
//! which must cost nothing when not asked for (the plain queries pass a zero-sized counter).
#![allow(missing_docs, reason = "criterion's macros")]
#![allow(clippy::unwrap_used, reason = "benchmark set-up")]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::sync::Arc;
use whitted_accel::{AccelKind, BuildParams, PrimitiveSet, TraversalCounters, build};
use whitted_geom::{Ray, Vec3};

#[path = "../tests/common/mod.rs"]
mod common;

fn teapot() -> PrimitiveSet {
    let (v, f) = common::read_obj("teapot.obj");
    let mut p = PrimitiveSet::default();
    p.add_mesh(&v, &f).unwrap();
    p
}

/// Rays from a sphere of radius 40 toward points inside the teapot's bounds.
fn rays(n: usize) -> Vec<Ray> {
    let mut s = 7u64;
    let mut next = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((s >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
    };
    (0..n)
        .map(|_| {
            let o = Vec3::new(next(), next(), next()).normalize_or(Vec3::X) * 40.0;
            let t = Vec3::new(next() * 16.0, next() * 8.0, next() * 10.0);
            Ray::new(o, t - o)
        })
        .collect()
}

fn traversal(c: &mut Criterion) {
    let prims = Arc::new(teapot());
    let rays = rays(4096);
    let mut g = c.benchmark_group("traversal");
    g.throughput(Throughput::Elements(rays.len() as u64));
    for kind in [AccelKind::Bvh, AccelKind::KdTree, AccelKind::Grid, AccelKind::Brute] {
        let accel = build(kind, prims.clone(), &BuildParams::default());
        let rays = if kind == AccelKind::Brute { &rays[..256] } else { &rays[..] };
        g.bench_function(format!("{kind}_closest"), |b| {
            b.iter(|| rays.iter().filter(|r| accel.closest_hit(black_box(r)).is_some()).count())
        });
        g.bench_function(format!("{kind}_occluded"), |b| {
            b.iter(|| rays.iter().filter(|r| accel.occluded(black_box(r))).count())
        });
        g.bench_function(format!("{kind}_closest_counted"), |b| {
            b.iter(|| {
                let mut counters = TraversalCounters::default();
                let hits = rays
                    .iter()
                    .filter(|r| accel.closest_hit_counted(black_box(r), &mut counters).is_some())
                    .count();
                (hits, counters.total())
            })
        });
    }
    g.finish();
}

criterion_group!(benches, traversal);
criterion_main!(benches);
