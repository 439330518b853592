//! Top-down BVH construction: binned SAH (the default), middle or equal-count splits, in
//! parallel over the upper levels, then flattened depth-first.

use super::binning::{BinInfo, BinMapping, SahCosts, blocks};
use super::node::BvhNode;
use super::{BvhParams, BvhSplit, MAX_DEPTH};
use whitted_geom::{Aabb, Vec3};

/// A primitive as the builder sees it.
#[derive(Clone, Copy, Debug)]
pub struct BuildPrim {
    /// Its box.
    pub bounds: Aabb,
    /// The centre of its box.
    pub centroid: Vec3,
    /// Its id in the primitive set.
    pub id: u32,
}

/// The tree before flattening.
enum BuildNode {
    Leaf { bounds: Aabb, start: u32, count: u32 },
    Interior { bounds: Aabb, axis: usize, children: Box<[BuildNode; 2]> },
}

/// Below this many primitives a subtree is built on the current thread (rayon's advice:
/// a sequential cut-off below which `join` stops splitting).
const PARALLEL_CUTOFF: usize = 4096;
/// Above this many primitives the binning pass itself runs in parallel chunks.
const PARALLEL_BINNING: usize = 64 * 1024;

fn bounds_of(prims: &[BuildPrim]) -> (Aabb, Aabb) {
    prims.iter().fold((Aabb::EMPTY, Aabb::EMPTY), |(b, c), p| (b.union(p.bounds), c.including(p.centroid)))
}

/// Moves the primitives for which `left` holds to the front; returns how many there are.
fn partition(prims: &mut [BuildPrim], left: impl Fn(&BuildPrim) -> bool) -> usize {
    let mut i = 0;
    for j in 0..prims.len() {
        if left(&prims[j]) {
            prims.swap(i, j);
            i += 1;
        }
    }
    i
}

/// Splits at the median centroid along `axis`.
fn equal_counts(prims: &mut [BuildPrim], axis: usize) -> usize {
    let mid = prims.len() / 2;
    prims.select_nth_unstable_by(mid, |a, b| a.centroid[axis].total_cmp(&b.centroid[axis]));
    mid
}

/// The SAH cost of splitting into `prims[..mid]` and `prims[mid..]`.
fn split_cost(prims: &[BuildPrim], mid: usize, node_area: f32, p: &BvhParams) -> f32 {
    let (l, _) = bounds_of(&prims[..mid]);
    let (r, _) = bounds_of(&prims[mid..]);
    let b = |n: usize| blocks(n as u32, p.block as u32);
    p.t_trav + (l.surface_area() * b(mid) + r.surface_area() * b(prims.len() - mid)) / node_area * p.t_isect
}

/// The best binned SAH split over every axis on which the centroids spread (Wald 2007
/// bins one axis; Embree bins all three, which finds better splits for the same bins),
/// as (mapping, split).
fn best_binned(
    prims: &[BuildPrim],
    centroid_bounds: &Aabb,
    area: f32,
    p: &BvhParams,
) -> Option<(BinMapping, f32, usize)> {
    let costs = SahCosts { t_trav: p.t_trav, t_isect: p.t_isect, block: p.block as u32 };
    let axes: &[usize] = if p.all_axes { &[0, 1, 2] } else { &[centroid_bounds.largest_axis()] };
    axes.iter()
        .filter_map(|&axis| BinMapping::on_axis(centroid_bounds, p.bins, axis))
        .filter_map(|m| {
            bin_prims(prims, &m).best_split(m.bins, area, &costs).map(|b| (m, b.cost, b.last_left_bin))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

fn bin_prims(prims: &[BuildPrim], mapping: &BinMapping) -> BinInfo {
    let bin_chunk = |chunk: &[BuildPrim]| {
        let mut info = BinInfo::default();
        for p in chunk {
            info.add(mapping.bin(p.centroid), &p.bounds);
        }
        info
    };
    if prims.len() >= PARALLEL_BINNING {
        use rayon::prelude::*;
        prims.par_chunks(16 * 1024).map(bin_chunk).reduce(BinInfo::default, |a, b| a.merge(&b))
    } else {
        bin_chunk(prims)
    }
}

/// Chooses where to split `prims` (inside `bounds`, centroids inside `centroid_bounds`),
/// or `None` to make a leaf. Returns the split axis and the count of the left side.
fn choose_split(
    prims: &mut [BuildPrim],
    bounds: &Aabb,
    centroid_bounds: &Aabb,
    p: &BvhParams,
) -> Option<(usize, usize)> {
    let n = prims.len();
    // All centroids equal: no split separates them.
    let mapping = BinMapping::new(centroid_bounds, p.bins)?;
    let axis = mapping.axis;
    let area = bounds.surface_area();
    let leaf_cost = blocks(n as u32, p.block as u32) * p.t_isect;
    let (axis, mid, cost) = match p.split {
        BvhSplit::Sah => {
            let (m, cost, last_left) = best_binned(prims, centroid_bounds, area, p)?;
            (m.axis, partition(prims, |q| m.bin(q.centroid) <= last_left), cost)
        }
        BvhSplit::Middle => {
            let centre = centroid_bounds.centroid()[axis];
            let mut mid = partition(prims, |q| q.centroid[axis] < centre);
            if mid == 0 || mid == n {
                mid = equal_counts(prims, axis);
            }
            (axis, mid, split_cost(prims, mid, area, p))
        }
        BvhSplit::EqualCounts => {
            let mid = equal_counts(prims, axis);
            (axis, mid, split_cost(prims, mid, area, p))
        }
    };
    if mid == 0 || mid == n {
        return None;
    }
    // A leaf when it costs no more than the best split (or its box has no area to split).
    if area.is_nan() || area <= 0.0 || leaf_cost <= cost {
        return None;
    }
    Some((axis, mid))
}

struct Built {
    node: BuildNode,
    nodes: usize,
    depth: usize,
}

fn build_node(prims: &mut [BuildPrim], start: u32, depth: usize, p: &BvhParams) -> Built {
    let (bounds, centroid_bounds) = bounds_of(prims);
    let n = prims.len();
    let split = if n <= p.leaf_size.max(1) || depth >= MAX_DEPTH {
        None
    } else {
        choose_split(prims, &bounds, &centroid_bounds, p)
    };
    let Some((axis, mid)) = split else {
        return Built { node: BuildNode::Leaf { bounds, start, count: n as u32 }, nodes: 1, depth };
    };
    let (left, right) = prims.split_at_mut(mid);
    let right_start = start + mid as u32;
    let (l, r) = if n >= PARALLEL_CUTOFF {
        rayon::join(|| build_node(left, start, depth + 1, p), || build_node(right, right_start, depth + 1, p))
    } else {
        (build_node(left, start, depth + 1, p), build_node(right, right_start, depth + 1, p))
    };
    Built {
        nodes: 1 + l.nodes + r.nodes,
        depth: l.depth.max(r.depth),
        node: BuildNode::Interior { bounds, axis, children: Box::new([l.node, r.node]) },
    }
}

fn flatten(node: &BuildNode, out: &mut Vec<BvhNode>) {
    match node {
        BuildNode::Leaf { bounds, start, count } => out.push(BvhNode::leaf(*bounds, *start, *count)),
        BuildNode::Interior { bounds, axis, children } => {
            let me = out.len();
            out.push(BvhNode::interior(*bounds, *axis, 0));
            flatten(&children[0], out);
            let second = out.len() as u32;
            out[me] = BvhNode::interior(*bounds, *axis, second);
            flatten(&children[1], out);
        }
    }
}

/// Builds the nodes over `prims`, which it reorders into leaf order. Returns the nodes in
/// depth-first order and the depth of the deepest leaf.
pub fn build(prims: &mut [BuildPrim], params: &BvhParams) -> (Vec<BvhNode>, usize) {
    if prims.is_empty() {
        return (Vec::new(), 0);
    }
    let built = build_node(prims, 0, 0, params);
    let mut nodes = Vec::with_capacity(built.nodes);
    flatten(&built.node, &mut nodes);
    (nodes, built.depth)
}
