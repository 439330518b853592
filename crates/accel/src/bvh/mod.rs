//! The bounding volume hierarchy: an object partition, each primitive in exactly one leaf.
//!
//! `binning.rs` holds the SAH sweep, `build.rs` the top-down construction, `node.rs` the
//! 32-byte node, `traverse.rs` the queries.

mod binning;
mod build;
mod node;
mod traverse;
mod wide;

pub use node::BvhNode;
pub use wide::Node4;

use crate::counters::{NoCounter, TraversalCounters};
use crate::packed::PackedPrim;
use crate::primitive::{Hit, PrimitiveSet};
use crate::stats::AccelStats;
use crate::validate::ValidationError;
use crate::{Accel, AccelKind};
use build::BuildPrim;
use std::sync::Arc;
use std::time::Instant;
use whitted_geom::{Ray, TriangleTest};

/// The deepest a BVH may grow; a node at this depth becomes a leaf.
pub const MAX_DEPTH: usize = 64;
pub use binning::MAX_BINS;

/// How a node's primitives are divided between its children.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BvhSplit {
    /// Binned surface area heuristic (Wald 2007).
    #[default]
    Sah,
    /// At the middle of the centroid bounds on the largest axis.
    Middle,
    /// At the median centroid on the largest axis.
    EqualCounts,
}

impl BvhSplit {
    /// The name used on the command line.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Sah => "sah",
            Self::Middle => "middle",
            Self::EqualCounts => "equal",
        }
    }
}

/// The node layout the BVH's queries walk.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BvhLayout {
    /// The binary tree of 32-byte nodes, near child first by the sign of the ray
    /// direction on the split axis.
    Binary,
    /// The binary tree collapsed to 4-wide nodes tested with SIMD, children visited
    /// nearest first.
    #[default]
    Wide4,
}

impl BvhLayout {
    /// The name used on the command line.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Binary => "binary",
            Self::Wide4 => "wide4",
        }
    }
}

/// BVH build settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BvhParams {
    /// The split method.
    pub split: BvhSplit,
    /// SAH bins (2 to 32).
    pub bins: usize,
    /// The cost of visiting a node, relative to `t_isect`.
    pub t_trav: f32,
    /// The cost of one primitive test.
    pub t_isect: f32,
    /// Nodes with at most this many primitives are always leaves.
    pub leaf_size: usize,
    /// The layout queries walk.
    pub layout: BvhLayout,
}

impl Default for BvhParams {
    /// Binned SAH with t_trav = 0.125 and t_isect = 1 (the mission's costs), 16 bins and
    /// single-primitive leaves allowed (see `docs/accel.md` for the measurements behind
    /// the bin count and leaf size).
    fn default() -> Self {
        Self {
            split: BvhSplit::Sah,
            bins: 16,
            t_trav: 0.125,
            t_isect: 1.0,
            leaf_size: 1,
            layout: BvhLayout::Wide4,
        }
    }
}

/// A BVH over a primitive set.
#[derive(Debug)]
pub struct Bvh {
    source: Arc<PrimitiveSet>,
    nodes: Vec<BvhNode>,
    /// The same tree collapsed to 4-wide nodes (empty for the binary layout).
    wide: Vec<Node4>,
    /// The primitives in leaf order.
    prims: Vec<PackedPrim>,
    test: TriangleTest,
    params: BvhParams,
    stats: AccelStats,
}

impl Bvh {
    /// Builds a BVH over the finite primitives of `prims`.
    #[must_use]
    pub fn new(prims: Arc<PrimitiveSet>, params: &BvhParams) -> Self {
        let start = Instant::now();
        let mut build_prims: Vec<BuildPrim> = (0..prims.len() as u32)
            .filter(|&id| prims.is_finite(id))
            .map(|id| {
                let bounds = prims.bounds(id);
                BuildPrim { bounds, centroid: bounds.centroid(), id }
            })
            .collect();
        let (nodes, depth) = build::build(&mut build_prims, params);
        let packed: Vec<PackedPrim> = build_prims.iter().map(|p| PackedPrim::new(&prims, p.id)).collect();
        let wide = if params.layout == BvhLayout::Wide4 { wide::collapse(&nodes) } else { Vec::new() };
        let mut bvh = Self {
            test: prims.triangle_test(),
            nodes,
            wide,
            prims: packed,
            params: *params,
            stats: AccelStats::default(),
            source: prims,
        };
        bvh.stats = bvh.compute_stats(start, depth);
        bvh
    }

    /// The nodes, in depth-first order.
    #[must_use]
    pub fn nodes(&self) -> &[BvhNode] {
        &self.nodes
    }

    fn compute_stats(&self, start: Instant, depth: usize) -> AccelStats {
        let leaves: Vec<&BvhNode> = self.nodes.iter().filter(|n| n.is_leaf()).collect();
        let root_area = self.nodes.first().map_or(0.0, |n| f64::from(n.bounds.surface_area()));
        // SAH cost of the tree: Σ interior S(n)/S(root)·t_trav + Σ leaves S(l)/S(root)·N·t_isect.
        let sah_cost = if root_area > 0.0 {
            self.nodes
                .iter()
                .map(|n| {
                    let p = f64::from(n.bounds.surface_area()) / root_area;
                    if n.is_leaf() {
                        p * f64::from(n.count()) * f64::from(self.params.t_isect)
                    } else {
                        p * f64::from(self.params.t_trav)
                    }
                })
                .sum()
        } else {
            self.prims.len() as f64
        };
        AccelStats {
            build_time: start.elapsed(),
            primitives: self.source.len(),
            dropped_primitives: self.source.len() - self.prims.len(),
            nodes: self.nodes.len(),
            leaves: leaves.len(),
            depth,
            primitive_references: self.prims.len(),
            max_leaf_primitives: leaves.iter().map(|n| n.count() as usize).max().unwrap_or(0),
            memory_bytes: self.nodes.len() * size_of::<BvhNode>()
                + self.prims.len() * size_of::<PackedPrim>(),
            sah_cost,
        }
    }
}

impl Bvh {
    /// The 4-wide layout covers every primitive slot exactly once, each child box holds
    /// what lies below it, and children come after their parent.
    fn validate_wide(&self) -> Result<(), ValidationError> {
        if self.params.layout != BvhLayout::Wide4 {
            return Ok(());
        }
        let n = self.prims.len();
        if n == 0 {
            return if self.wide.is_empty() {
                Ok(())
            } else {
                Err(ValidationError::Structure("wide nodes without primitives".into()))
            };
        }
        let mut covered = vec![false; n];
        let mut stack = vec![(0usize, None::<whitted_geom::Aabb>)];
        while let Some((i, parent_box)) = stack.pop() {
            let node = self
                .wide
                .get(i)
                .ok_or_else(|| ValidationError::Structure(format!("wide node {i} out of range")))?;
            for slot in 0..4 {
                let b = node.child_bounds(slot);
                if b.is_empty() {
                    continue;
                }
                if let Some(p) = parent_box
                    && !p.contains_box(&b)
                {
                    return Err(ValidationError::Bounds {
                        node: i,
                        what: format!("wide child {slot} outside its parent's box"),
                    });
                }
                let (child, count) = node.child(slot);
                if count == 0 {
                    if child as usize <= i {
                        return Err(ValidationError::Structure(format!(
                            "wide node {i}: child {child} not after it"
                        )));
                    }
                    stack.push((child as usize, Some(b)));
                } else {
                    let (first, count) = (child as usize, count as usize);
                    for k in first..first + count {
                        let c = covered.get_mut(k).ok_or_else(|| {
                            ValidationError::Structure(format!("wide leaf reaches slot {k}"))
                        })?;
                        if std::mem::replace(c, true) {
                            return Err(ValidationError::Structure(format!("slot {k} in two wide leaves")));
                        }
                        if !b.contains_box(&self.source.bounds(self.prims[k].id())) {
                            return Err(ValidationError::Bounds {
                                node: i,
                                what: format!("primitive {} outside its wide leaf", self.prims[k].id()),
                            });
                        }
                    }
                }
            }
        }
        match covered.iter().position(|c| !c) {
            Some(k) => Err(ValidationError::Structure(format!("slot {k} in no wide leaf"))),
            None => Ok(()),
        }
    }
}

impl Accel for Bvh {
    fn kind(&self) -> AccelKind {
        AccelKind::Bvh
    }
    fn primitives(&self) -> &PrimitiveSet {
        &self.source
    }
    fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        self.closest(ray, &mut NoCounter)
    }
    fn occluded(&self, ray: &Ray) -> bool {
        self.any(ray, &mut NoCounter)
    }
    fn closest_hit_counted(&self, ray: &Ray, counters: &mut TraversalCounters) -> Option<Hit> {
        self.closest(ray, counters)
    }
    fn occluded_counted(&self, ray: &Ray, counters: &mut TraversalCounters) -> bool {
        self.any(ray, counters)
    }
    fn stats(&self) -> &AccelStats {
        &self.stats
    }

    fn validate(&self) -> Result<(), ValidationError> {
        let n = self.prims.len();
        if n == 0 {
            return if self.nodes.is_empty() {
                Ok(())
            } else {
                Err(ValidationError::Structure("nodes without primitives".into()))
            };
        }
        if self.nodes.len() > 2 * n - 1 {
            return Err(ValidationError::Structure(format!(
                "{} nodes for {n} primitives (at most 2n − 1)",
                self.nodes.len()
            )));
        }
        let mut covered = vec![false; n];
        // Walk from the root, checking each child lies in its parent and leaves tile the array.
        let mut stack = vec![(0usize, None::<usize>, 0usize)];
        let mut max_depth = 0;
        while let Some((i, parent, depth)) = stack.pop() {
            let node = self
                .nodes
                .get(i)
                .ok_or_else(|| ValidationError::Structure(format!("child index {i} out of range")))?;
            max_depth = max_depth.max(depth);
            if let Some(p) = parent
                && !self.nodes[p].bounds.contains_box(&node.bounds)
            {
                return Err(ValidationError::Bounds {
                    node: i,
                    what: format!("box not inside its parent {p}"),
                });
            }
            if node.is_leaf() {
                let (first, count) = (node.offset() as usize, node.count() as usize);
                if first + count > n {
                    return Err(ValidationError::Structure(format!("leaf {i} reaches past the primitives")));
                }
                for (k, c) in covered.iter_mut().enumerate().skip(first).take(count) {
                    if std::mem::replace(c, true) {
                        return Err(ValidationError::Structure(format!("primitive slot {k} in two leaves")));
                    }
                    if !node.bounds.contains_box(&self.source.bounds(self.prims[k].id())) {
                        return Err(ValidationError::Bounds {
                            node: i,
                            what: format!("primitive {} outside its leaf", self.prims[k].id()),
                        });
                    }
                }
            } else {
                let second = node.offset() as usize;
                if second <= i + 1 {
                    return Err(ValidationError::Structure(format!(
                        "node {i}: second child {second} not after the first"
                    )));
                }
                stack.push((i + 1, Some(i), depth + 1));
                stack.push((second, Some(i), depth + 1));
            }
        }
        if let Some(k) = covered.iter().position(|c| !c) {
            return Err(ValidationError::Structure(format!("primitive slot {k} in no leaf")));
        }
        self.validate_wide()?;
        if max_depth != self.stats.depth || max_depth > MAX_DEPTH {
            return Err(ValidationError::Structure(format!(
                "depth {max_depth}, recorded {}",
                self.stats.depth
            )));
        }
        // Every finite primitive of the set, exactly once.
        let mut ids: Vec<u32> = self.prims.iter().map(PackedPrim::id).collect();
        ids.sort_unstable();
        let expected: Vec<u32> =
            (0..self.source.len() as u32).filter(|&i| self.source.is_finite(i)).collect();
        if ids != expected {
            let missing = expected.iter().find(|e| ids.binary_search(e).is_err()).copied().unwrap_or(0);
            return Err(ValidationError::Unreferenced(missing));
        }
        Ok(())
    }
}
