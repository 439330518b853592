//! Top-down BVH construction: binned SAH (the default), middle or equal-count splits, in
//! parallel over the upper levels, each node written in depth-first order as it is made.

use super::binning::{BinInfo, BinMapping, SahCosts, blocks};
use super::build_prim::{Box4, BuildPrim};
use super::node::BvhNode;
use super::{BvhParams, BvhSplit, Isa, MAX_DEPTH};
use whitted_geom::Aabb;

/// Below this many primitives a subtree is built on the current thread (rayon's advice:
/// a sequential cut-off below which `join` stops splitting).
const PARALLEL_CUTOFF: usize = 4096;
/// Above this many primitives the binning pass itself runs in parallel chunks.
const PARALLEL_BINNING: usize = 64 * 1024;

fn bounds_of(prims: &[BuildPrim]) -> Bounds {
    let (bounds, centroids) = prims
        .iter()
        .fold((Box4::EMPTY, Box4::EMPTY), |(b, c), p| (b.union(p.bounds()), c.including(p.centroid())));
    Bounds { bounds, centroids }
}

/// Moves the primitives for which `left` holds to the front; returns how many there are.
///
/// Without a branch on `left`: every element is swapped with the first of the right
/// side (which leaves the right side a right side, in another order) and the boundary
/// moves by `left`. The branch it replaces went either way for half the primitives of
/// every split. Only the order within each side changes, which nothing downstream
/// depends on: the SAH bins by exact min/max, and hits are chosen by (t, id).
#[inline(always)]
fn partition(prims: &mut [BuildPrim], left: impl Fn(&BuildPrim) -> bool) -> usize {
    let mut i = 0;
    for j in 0..prims.len() {
        let go = left(&prims[j]);
        prims.swap(i, j);
        i += usize::from(go);
    }
    i
}

/// Splits at the median centroid along `axis`.
fn equal_counts(prims: &mut [BuildPrim], axis: usize) -> usize {
    let mid = prims.len() / 2;
    let key = |p: &BuildPrim| p.centroid().to_array()[axis];
    prims.select_nth_unstable_by(mid, |a, b| key(a).total_cmp(&key(b)));
    mid
}

/// The SAH cost of splitting into `prims[..mid]` and `prims[mid..]`.
fn split_cost(prims: &[BuildPrim], mid: usize, node_area: f32, p: &BvhParams) -> f32 {
    let (l, r) = (bounds_of(&prims[..mid]).bounds, bounds_of(&prims[mid..]).bounds);
    let b = |n: usize| blocks(n as u32, p.block as u32);
    p.t_trav + (l.surface_area() * b(mid) + r.surface_area() * b(prims.len() - mid)) / node_area * p.t_isect
}

/// The best binned SAH split over every axis on which the centroids spread (Wald 2007
/// bins one axis; Embree bins all three, which finds better splits for the same bins):
/// its mapping, cost, last left bin and the two sides' boxes, read from the bins (which
/// are not returned: at 2 KiB, copying them out cost a tenth of the dragon's build
/// instructions, 3.30 G → 2.98 G, callgrind).
/// `longest` is the mapping along the centroids' longest axis, which the caller has
/// already made.
fn best_binned(
    prims: &[BuildPrim],
    centroid_bounds: &Aabb,
    longest: BinMapping,
    area: f32,
    p: &BvhParams,
    info: &mut BinInfo,
    avx2: bool,
) -> Option<(BinMapping, f32, usize, Bounds, Bounds)> {
    let costs = SahCosts { t_trav: p.t_trav, t_isect: p.t_isect, block: p.block as u32 };
    let mut best: Option<(BinMapping, f32, usize, Bounds, Bounds)> = None;
    let mappings = (0..3).filter(|&axis| p.all_axes || axis == longest.axis).filter_map(|axis| {
        if axis == longest.axis { Some(longest) } else { BinMapping::on_axis(centroid_bounds, p.bins, axis) }
    });
    for m in mappings {
        bin_prims(prims, &m, info, avx2);
        let Some(split) = info.best_split(m.bins, area, &costs) else { continue };
        if best.as_ref().is_some_and(|b| b.1.total_cmp(&split.cost).is_le()) {
            continue;
        }
        let side = |range| {
            let (bounds, centroids) = info.side(range);
            Bounds { bounds, centroids }
        };
        let last = split.last_left_bin;
        best = Some((m, split.cost, last, side(0..last + 1), side(last + 1..m.bins)));
    }
    best
}

/// Bins `prims` into `info` (the first `mapping.bins` bins; it is reset first). `info` is
/// the caller's scratch, reused from node to node: a fresh one per node (2 KiB to set)
/// cost 3 % of the dragon's build instructions (3.03 G → 2.93 G, callgrind), mostly in
/// the many small nodes near the leaves.
///
/// With `avx2` (the CPU has it, and the build is not forced to the portable path), the
/// same bins from `binning_x86.rs`'s loop: 514 M → 4xx M instructions for the dragon's
/// binning (callgrind).
fn bin_prims(prims: &[BuildPrim], mapping: &BinMapping, info: &mut BinInfo, avx2: bool) {
    let bin_chunk = |chunk: &[BuildPrim], info: &mut BinInfo| {
        #[cfg(target_arch = "x86_64")]
        if avx2 {
            use super::binning_x86::bin_chunk_avx2;
            // SAFETY: `avx2` is set only where the CPU has AVX2 (`uses_avx2`).
            #[allow(unsafe_code, reason = "a call into AVX2 code after the CPU was checked for it")]
            unsafe {
                match mapping.axis {
                    0 => bin_chunk_avx2::<0>(chunk, mapping, info, TWO_BIN_SETS),
                    1 => bin_chunk_avx2::<1>(chunk, mapping, info, TWO_BIN_SETS),
                    _ => bin_chunk_avx2::<2>(chunk, mapping, info, TWO_BIN_SETS),
                }
            }
            return;
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = avx2;
        match mapping.axis {
            0 => bin_chunk::<0>(chunk, mapping, info),
            1 => bin_chunk::<1>(chunk, mapping, info),
            _ => bin_chunk::<2>(chunk, mapping, info),
        }
    };
    if prims.len() >= PARALLEL_BINNING && rayon::current_num_threads() > 1 {
        use rayon::prelude::*;
        *info = prims
            .par_chunks(16 * 1024)
            .map(|chunk| {
                let mut info = BinInfo::default();
                bin_chunk(chunk, &mut info);
                info
            })
            .reduce(BinInfo::default, |a, b| a.merge(&b));
    } else {
        info.reset();
        bin_chunk(prims, info);
    }
}

/// Adds `chunk` to the bins of `mapping`, whose axis is `AXIS` (a constant, so that the
/// centroid's lane is taken by a shuffle: through memory, by a run-time index, the store
/// and reload were the loop's longest latency, `perf annotate`).
///
/// Above `TWO_BIN_SETS` primitives, alternate ones go to a second set of bins, merged at
/// the end: two primitives in a row that fall in one bin then do not wait for each other
/// (the bin's box is stored by one and loaded by the next).
fn bin_chunk<const AXIS: usize>(chunk: &[BuildPrim], mapping: &BinMapping, info: &mut BinInfo) {
    let add = |info: &mut BinInfo, p: &BuildPrim| {
        let c = p.centroid();
        info.add(mapping.bin_on::<AXIS>(c), p.bounds(), c);
    };
    let paired = if chunk.len() < TWO_BIN_SETS { 0 } else { chunk.len() & !1 };
    let (pairs, rest) = chunk.split_at(paired);
    if !pairs.is_empty() {
        let mut second = BinInfo::default();
        for pair in pairs.chunks_exact(2) {
            add(info, &pair[0]);
            add(&mut second, &pair[1]);
        }
        *info = info.merge_first(&second, mapping.bins);
    }
    for p in rest {
        add(info, p);
    }
}

/// The node size from which `bin_chunk` uses two sets of bins.
const TWO_BIN_SETS: usize = 128;

/// Moves the primitives of bins 0 ..= `last_left` of `m` to the front (see `partition`);
/// returns how many there are.
#[inline(always)]
pub(super) fn partition_bins(prims: &mut [BuildPrim], m: &BinMapping, last_left: usize) -> usize {
    match m.axis {
        0 => partition(prims, |q| m.goes_left::<0>(q.centroid_on::<0>(), last_left)),
        1 => partition(prims, |q| m.goes_left::<1>(q.centroid_on::<1>(), last_left)),
        _ => partition(prims, |q| m.goes_left::<2>(q.centroid_on::<2>(), last_left)),
    }
}

/// `partition_bins`, compiled for AVX2 where `avx2` says the CPU has it.
fn partition_in_bins(prims: &mut [BuildPrim], m: &BinMapping, last_left: usize, avx2: bool) -> usize {
    #[cfg(target_arch = "x86_64")]
    if avx2 {
        // SAFETY: `avx2` is set only where the CPU has AVX2 (`uses_avx2`).
        #[allow(unsafe_code, reason = "a call into AVX2 code after the CPU was checked for it")]
        return unsafe { super::binning_x86::partition_bins_avx2(prims, m, last_left) };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = avx2;
    partition_bins(prims, m, last_left)
}

/// Whether a build with `isa` runs `binning_x86.rs`'s loops: where the CPU has AVX2,
/// unless the portable path is asked for.
fn uses_avx2(isa: Isa) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        isa != Isa::Portable && is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = isa;
        false
    }
}

/// A node's box and the box of its primitives' centroids.
#[derive(Clone, Copy, Debug)]
struct Bounds {
    bounds: Box4,
    centroids: Box4,
}

/// A split: its axis, the count of the left side, and both sides' boxes.
struct Split {
    axis: usize,
    mid: usize,
    left: Bounds,
    right: Bounds,
}

/// Chooses where to split `prims` (inside `b`), or `None` to make a leaf, and moves the
/// left side's primitives to the front, with both sides' boxes (for the SAH, from the
/// bins, which hold exactly the primitives of each side; otherwise measured after the
/// partition).
fn choose_split(
    prims: &mut [BuildPrim],
    b: &Bounds,
    p: &BvhParams,
    info: &mut BinInfo,
    avx2: bool,
) -> Option<Split> {
    let n = prims.len();
    let centroids = b.centroids.aabb();
    // All centroids equal: no split separates them.
    let mapping = BinMapping::new(&centroids, p.bins)?;
    let axis = mapping.axis;
    let area = b.bounds.surface_area();
    let leaf_cost = blocks(n as u32, p.block as u32) * p.t_isect;
    let measured = |prims: &[BuildPrim], mid: usize| (bounds_of(&prims[..mid]), bounds_of(&prims[mid..]));
    let (axis, mid, cost, (left, right)) = match p.split {
        BvhSplit::Sah => {
            let (m, cost, last_left, left, right) =
                best_binned(prims, &centroids, mapping, area, p, info, avx2)?;
            let mid = partition_in_bins(prims, &m, last_left, avx2);
            (m.axis, mid, cost, (left, right))
        }
        BvhSplit::Middle => {
            let centre = centroids.centroid().to_array()[axis];
            let mut mid = partition(prims, |q| q.centroid().to_array()[axis] < centre);
            if mid == 0 || mid == n {
                mid = equal_counts(prims, axis);
            }
            (axis, mid, split_cost(prims, mid, area, p), measured(prims, mid))
        }
        BvhSplit::EqualCounts => {
            let mid = equal_counts(prims, axis);
            (axis, mid, split_cost(prims, mid, area, p), measured(prims, mid))
        }
    };
    if mid == 0 || mid == n {
        return None;
    }
    // A leaf when it costs no more than the best split (or its box has no area to split).
    if area.is_nan() || area <= 0.0 || leaf_cost <= cost {
        return None;
    }
    Some(Split { axis, mid, left, right })
}

/// Builds the subtree over `prims` (the primitives `start ..` of the leaf order, inside
/// `b`) and appends its nodes to `out` depth first, the subtree's root first; returns the
/// depth of its deepest leaf. Subtrees of `ctx.parallel_from` primitives or more build
/// their two halves in parallel, the second into a vector of its own that is appended
/// after the first, its child indices shifted. Nothing is allocated per node.
fn build_node(
    prims: &mut [BuildPrim],
    start: u32,
    depth: usize,
    b: Bounds,
    ctx: &Ctx<'_>,
    out: &mut Vec<BvhNode>,
    info: &mut BinInfo,
) -> usize {
    let (n, p) = (prims.len(), ctx.params);
    let split = if n <= p.leaf_size.max(1) || depth >= MAX_DEPTH {
        None
    } else {
        choose_split(prims, &b, p, info, ctx.avx2)
    };
    let Some(Split { axis, mid, left: lb, right: rb }) = split else {
        out.push(BvhNode::leaf(b.bounds.aabb(), start, n as u32));
        return depth;
    };
    let me = out.len();
    out.push(BvhNode::interior(b.bounds.aabb(), axis, 0));
    let (left, right) = prims.split_at_mut(mid);
    let right_start = start + mid as u32;
    let (second, l, r) = if n >= ctx.parallel_from {
        let (l, (nodes, r)) = rayon::join(
            || build_node(left, start, depth + 1, lb, ctx, out, info),
            || {
                // Marked for huge pages as the main vector is (see `build`).
                let mut nodes = crate::pages::with_capacity(node_bound(right.len()), p.huge_pages);
                let r =
                    build_node(right, right_start, depth + 1, rb, ctx, &mut nodes, &mut BinInfo::default());
                (nodes, r)
            },
        );
        let second = out.len() as u32;
        out.extend(nodes.into_iter().map(|node| node.shifted(second)));
        (second, l, r)
    } else {
        let l = build_node(left, start, depth + 1, lb, ctx, out, info);
        let second = out.len() as u32;
        (second, l, build_node(right, right_start, depth + 1, rb, ctx, out, info))
    };
    out[me] = BvhNode::interior(b.bounds.aabb(), axis, second);
    l.max(r)
}

/// Builds the nodes over `prims`, which it reorders into leaf order. Returns the nodes in
/// depth-first order and the depth of the deepest leaf.
pub fn build(prims: &mut [BuildPrim], params: &BvhParams) -> (Vec<BvhNode>, usize) {
    if prims.is_empty() {
        return (Vec::new(), 0);
    }
    let bounds = bounds_of(prims);
    let mut nodes = crate::pages::with_capacity(node_bound(prims.len()), params.huge_pages);
    let threads = rayon::current_num_threads();
    // Enough subtrees for every thread to keep busy (16 per thread), and no more: the
    // second half of every parallel split is written to a vector of its own and copied
    // after the first; with the old fixed cut-off of 4096 primitives each node was copied
    // about four times, and on one thread for nothing.
    let parallel_from =
        if threads > 1 { (prims.len() / (16 * threads)).max(PARALLEL_CUTOFF) } else { usize::MAX };
    let ctx = Ctx { params, parallel_from, avx2: uses_avx2(params.isa) };
    let depth = build_node(prims, 0, 0, bounds, &ctx, &mut nodes, &mut BinInfo::default());
    (nodes, depth)
}

/// The most nodes a binary tree over `n` ≥ 1 primitives can have, 2n − 1, as the
/// capacity of the vectors the nodes are written to. Only the pages written are ever
/// touched, so the bound costs address space, not memory; the estimate it replaces,
/// 2n / leaf size, was short (the dragon has 517,787 nodes for 871,414 primitives, where
/// it reserved 435,708), and the vector grew by copying its 14 MB into a new 28 MB one,
/// every page of which was faulted in again.
fn node_bound(n: usize) -> usize {
    (2 * n).saturating_sub(1).max(1)
}

/// What every node of one build shares: the settings and the subtree size from which the
/// two halves are built in parallel.
struct Ctx<'a> {
    params: &'a BvhParams,
    parallel_from: usize,
    /// The binning and partition loops from `binning_x86.rs` (`uses_avx2`).
    avx2: bool,
}
