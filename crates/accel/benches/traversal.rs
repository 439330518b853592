//! Each structure's queries on the teapot, and the same queries with traversal counters,
//! which must cost nothing when not asked for (the plain queries pass a zero-sized counter);
//! the BVH's layouts and instruction sets side by side; one wide node's box test; and the
//! BVH build per layout.
#![allow(missing_docs, reason = "criterion's macros")]
#![allow(clippy::unwrap_used, reason = "benchmark set-up")]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::sync::Arc;
use whitted_accel::{
    Accel, AccelKind, BuildParams, Bvh, BvhLayout, BvhParams, Isa, PrimitiveSet, TraversalCounters, build,
};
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

/// The BVH's layouts and, for the 8-wide one, every instruction set this CPU runs: both
/// queries on the same rays.
fn bvh_layouts(c: &mut Criterion) {
    let prims = Arc::new(teapot());
    let rays = rays(4096);
    let mut g = c.benchmark_group("bvh_layouts");
    g.throughput(Throughput::Elements(rays.len() as u64));
    let mut layouts = vec![
        ("binary".to_string(), BvhLayout::Binary, Isa::Auto),
        ("wide4".into(), BvhLayout::Wide4, Isa::Auto),
    ];
    layouts
        .extend(Isa::supported().into_iter().map(|i| (format!("wide8_{}", i.name()), BvhLayout::Wide8, i)));
    for (name, layout, isa) in layouts {
        let bvh = Bvh::new(prims.clone(), &BvhParams { layout, isa, ..BvhParams::default() });
        g.bench_function(format!("{name}_closest"), |b| {
            b.iter(|| rays.iter().filter(|r| bvh.closest_hit(black_box(r)).is_some()).count())
        });
        g.bench_function(format!("{name}_occluded"), |b| {
            b.iter(|| rays.iter().filter(|r| bvh.occluded(black_box(r))).count())
        });
        // The batch queries on the same rays (two rays in flight in the 8-wide walks).
        let mut hits = vec![None; rays.len()];
        g.bench_function(format!("{name}_closest_batch"), |b| {
            b.iter(|| {
                bvh.closest_hits(black_box(&rays), &mut hits);
                hits.iter().filter(|h| h.is_some()).count()
            })
        });
        let mut blocked = vec![false; rays.len()];
        g.bench_function(format!("{name}_occluded_batch"), |b| {
            b.iter(|| {
                bvh.occluded_many(black_box(&rays), &mut blocked);
                blocked.iter().filter(|&&o| o).count()
            })
        });
    }
    g.finish();
}

/// One wide node's box test in isolation: 8 small triangles on a 2×2×2 lattice give a
/// root whose children are all leaves, and rays through the gap between them hit the
/// root's box but none of its children, so each query is the ray set-up and one node test
/// (two for the 4-wide tree).
fn node_test(c: &mut Criterion) {
    let mut p = PrimitiveSet::default();
    let mut verts = Vec::new();
    let mut faces = Vec::new();
    for i in 0..8u32 {
        let at = Vec3::new((i % 2) as f32, (i / 2 % 2) as f32, (i / 4) as f32) * 2.0;
        verts.extend([at, at + Vec3::new(0.5, 0.0, 0.0), at + Vec3::new(0.0, 0.5, 0.5)]);
        faces.push([3 * i, 3 * i + 1, 3 * i + 2]);
    }
    p.add_mesh(&verts, &faces).unwrap();
    let prims = Arc::new(p);
    // Along z through x = y = 1 + 2k: between the lattice's columns.
    let rays: Vec<Ray> = (0..1024)
        .map(|i| {
            Ray::new(Vec3::new(1.0 + 2.0 * (i % 3) as f32, 1.0 + 2.0 * (i / 3 % 3) as f32, -5.0), Vec3::Z)
        })
        .collect();
    let mut g = c.benchmark_group("bvh_node_test");
    g.throughput(Throughput::Elements(rays.len() as u64));
    let mut layouts = vec![("wide4".to_string(), BvhLayout::Wide4, Isa::Auto)];
    layouts
        .extend(Isa::supported().into_iter().map(|i| (format!("wide8_{}", i.name()), BvhLayout::Wide8, i)));
    for (name, layout, isa) in layouts {
        let bvh = Bvh::new(prims.clone(), &BvhParams { layout, isa, leaf_size: 1, ..BvhParams::default() });
        assert!(rays.iter().all(|r| bvh.closest_hit(r).is_none()), "the rays pass between the triangles");
        g.bench_function(name, |b| {
            b.iter(|| rays.iter().filter(|r| bvh.closest_hit(black_box(r)).is_some()).count())
        });
    }
    g.finish();
}

/// The BVH build on the teapot, once per layout: the binned SAH, the leaf blocks and the
/// collapse (whole builds per second; `whitted info MESH --threads N` times big meshes).
fn bvh_build(c: &mut Criterion) {
    let prims = Arc::new(teapot());
    let mut g = c.benchmark_group("bvh_build");
    g.throughput(Throughput::Elements(prims.len() as u64));
    for layout in [BvhLayout::Binary, BvhLayout::Wide4, BvhLayout::Wide8] {
        let params = BvhParams { layout, ..BvhParams::default() };
        g.bench_function(layout.name(), |b| {
            b.iter(|| Bvh::new(black_box(prims.clone()), &params).layout_nodes())
        });
    }
    g.finish();
}

criterion_group!(benches, traversal, bvh_layouts, node_test, bvh_build);
criterion_main!(benches);
