//! The bounding volume hierarchy: an object partition, each primitive in exactly one leaf.
//!
//! `binning.rs` holds the SAH sweep, `build.rs` the top-down construction, `node.rs` the
//! 32-byte binary node, `traverse.rs` the queries; the layouts the queries walk are the
//! binary tree, `wide.rs` (4-wide nodes) and `wide8.rs` (8-wide nodes, with the AVX2 and
//! AVX-512 walks in `wide8_x86.rs` and their batch walk, two rays in flight, in
//! `wide8_pair.rs`), made by `collapse.rs` from the binary tree, with their leaves in the
//! blocks of `block.rs`.

mod binning;
#[cfg(target_arch = "x86_64")]
mod binning_x86;
pub(crate) mod block;
mod build;
mod build_prim;
mod collapse;
mod node;
mod stable_rank;
mod traverse;
mod wide;
mod wide8;
#[cfg(target_arch = "x86_64")]
mod wide8_pair;
#[cfg(target_arch = "x86_64")]
mod wide8_x86;

pub use node::BvhNode;
pub use wide8::Isa;

use block::{Block, SourcePrims};
use wide::Node4;
use wide8::Node8;
#[cfg(not(target_arch = "x86_64"))]
use wide8::PortableKernel as Kernel;
#[cfg(target_arch = "x86_64")]
use wide8_x86::Kernel;

use crate::packed::PackedPrim;
use crate::param_list::{ParamValue, by_name};
use crate::primitive::PrimitiveSet;
use crate::stats::AccelStats;
use crate::validate::ValidationError;
use crate::{AccelKind, ParamError};
use build_prim::BuildPrim;
use rayon::prelude::*;
use std::str::FromStr;
use std::sync::Arc;
use std::time::Instant;
use whitted_geom::TriangleTest;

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
    /// Every split method, the default first.
    pub const ALL: [BvhSplit; 3] = [BvhSplit::Sah, BvhSplit::Middle, BvhSplit::EqualCounts];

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
    Wide4,
    /// The binary tree collapsed to 8-wide nodes tested with AVX2 or AVX-512 (or the
    /// portable walk), children visited in a per-octant order fixed at build time.
    #[default]
    Wide8,
}

impl BvhLayout {
    /// Every layout.
    pub const ALL: [BvhLayout; 3] = [BvhLayout::Binary, BvhLayout::Wide4, BvhLayout::Wide8];

    /// The name used on the command line.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Binary => "binary",
            Self::Wide4 => "wide4",
            Self::Wide8 => "wide8",
        }
    }
}

impl FromStr for BvhSplit {
    type Err = ParamError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        by_name(&Self::ALL, Self::name, s, "sah, middle or equal")
    }
}

impl FromStr for BvhLayout {
    type Err = ParamError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        by_name(&Self::ALL, Self::name, s, "binary, wide4 or wide8")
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
    /// Primitives a leaf tests at once: the SAH charges a leaf ⌈n / block⌉ tests.
    pub block: usize,
    /// Bin on all three axes (or only on the centroids' longest).
    pub all_axes: bool,
    /// The layout queries walk.
    pub layout: BvhLayout,
    /// The instruction set of the 8-wide walks, and of the build's binning and partition
    /// loops (`Portable` builds with the portable loops; any other with the AVX2 loops
    /// where the CPU has AVX2: the same tree either way).
    pub isa: Isa,
    /// Write the build's references and binary nodes, and the 8-wide layout's nodes and
    /// blocks, into memory marked for transparent huge pages, where the system has them
    /// (see `pages.rs`).
    pub huge_pages: bool,
}

impl Default for BvhParams {
    /// Binned SAH along the centroids' longest axis with t_trav = 0.125 and t_isect = 1
    /// per block of 4 primitives (the mission's costs, charged per leaf block), 16 bins,
    /// and nodes of up to 4 primitives kept as leaves, in the 8-wide layout with the best
    /// instruction set the CPU has. The leaf size and block of 4 match the 4-triangle SIMD
    /// leaf test; binning all three axes is an option (`all_axes`) that costs a third more
    /// shadow-ray work on the Cornell box; `docs/accel.md` gives the measurements behind
    /// each choice.
    fn default() -> Self {
        Self {
            split: BvhSplit::Sah,
            bins: 16,
            t_trav: 0.125,
            t_isect: 1.0,
            leaf_size: 4,
            block: 4,
            all_axes: false,
            layout: BvhLayout::Wide8,
            isa: Isa::Auto,
            huge_pages: true,
        }
    }
}

impl BvhParams {
    /// Sets field `v.field()` from its value; `false` for a name that is none of the
    /// fields (see [`crate::BuildParams::set`]).
    pub(crate) fn set(&mut self, v: &ParamValue<'_>) -> Result<bool, ParamError> {
        match v.field() {
            "split" => self.split = v.value().parse().map_err(|e| v.named(e))?,
            "layout" => self.layout = v.value().parse().map_err(|e| v.named(e))?,
            "isa" => {
                let isa: Isa = v.value().parse().map_err(|e| v.named(e))?;
                if !isa.available() {
                    let here = Isa::supported().into_iter().map(Isa::name).collect::<Vec<_>>().join(", ");
                    return Err(
                        v.named(ParamError(format!("this CPU cannot run {} (it runs: {here})", v.value())))
                    );
                }
                self.isa = isa;
            }
            "bins" => self.bins = v.int(2, MAX_BINS)?,
            "t_trav" => self.t_trav = v.float(0.0)?,
            "t_isect" => self.t_isect = v.float(1e-6)?,
            "leaf_size" => self.leaf_size = v.int(1, 1 << 20)?,
            "block" => self.block = v.int(1, 64)?,
            "all_axes" => self.all_axes = v.bool()?,
            "huge_pages" => self.huge_pages = v.bool()?,
            _ => return Ok(false),
        }
        Ok(true)
    }
}

/// A BVH over a primitive set.
#[derive(Debug)]
pub struct Bvh {
    source: Arc<PrimitiveSet>,
    /// The binary layout: nodes in depth-first order and primitives in leaf order (both
    /// empty for the wide layout, which keeps only what it walks).
    nodes: Vec<BvhNode>,
    prims: Vec<PackedPrim>,
    /// The wide layouts: 4-wide or 8-wide nodes (one of the two is empty) and the leaves'
    /// blocks of up to four triangles.
    wide: Vec<Node4>,
    wide8: Vec<Node8>,
    blocks: Vec<Block>,
    kernel: Kernel,
    /// The binary tree's node count and the finite primitives it was built over.
    binary_nodes: usize,
    finite: usize,
    test: TriangleTest,
    params: BvhParams,
    stats: AccelStats,
}

impl Bvh {
    /// Builds a BVH over the finite primitives of `prims`.
    #[must_use]
    pub fn new(prims: Arc<PrimitiveSet>, params: &BvhParams) -> Self {
        let start = Instant::now();
        let mut build_prims = references(&prims, params.huge_pages);
        let (mut nodes, depth) = build::build(&mut build_prims, params);
        // The binary layout walks packed primitives in leaf order; the wide layouts pack
        // theirs into blocks as they collapse the tree (`SourcePrims`).
        let packed: Vec<PackedPrim> = if params.layout == BvhLayout::Binary {
            // Built into room for the most nodes there could be; kept, it keeps only its own.
            nodes.shrink_to_fit();
            build_prims.par_iter().map(|p| PackedPrim::new(&prims, p.id())).collect()
        } else {
            Vec::new()
        };
        let mut stats = tree_stats(&nodes, params, depth);
        let (binary_nodes, finite) = (nodes.len(), build_prims.len());
        let mut bvh = Self {
            test: prims.triangle_test(),
            nodes,
            prims: packed,
            wide: Vec::new(),
            wide8: Vec::new(),
            blocks: Vec::new(),
            kernel: Kernel::new(params.isa),
            binary_nodes,
            finite,
            params: *params,
            stats: AccelStats::default(),
            source: prims,
        };
        match params.layout {
            BvhLayout::Binary => {}
            BvhLayout::Wide4 => {
                let leaves = SourcePrims { refs: &build_prims, set: &bvh.source };
                (bvh.wide, bvh.blocks) = wide::collapse(&bvh.nodes, &leaves);
            }
            BvhLayout::Wide8 => {
                let leaves = SourcePrims { refs: &build_prims, set: &bvh.source };
                (bvh.wide8, bvh.blocks) = wide8::collapse(&bvh.nodes, &leaves, params.huge_pages);
            }
        }
        if params.layout != BvhLayout::Binary {
            bvh.nodes = Vec::new();
            bvh.prims = Vec::new();
        }
        stats.build_time = start.elapsed();
        stats.primitives = bvh.source.len();
        stats.dropped_primitives = bvh.source.len() - finite;
        stats.memory_bytes = bvh.nodes.len() * size_of::<BvhNode>()
            + bvh.prims.len() * size_of::<PackedPrim>()
            + bvh.wide.len() * size_of::<Node4>()
            + bvh.wide8.len() * size_of::<Node8>()
            + bvh.blocks.len() * size_of::<Block>();
        bvh.stats = stats;
        bvh
    }

    /// The binary nodes in depth-first order (empty for the wide layout).
    #[must_use]
    pub fn nodes(&self) -> &[BvhNode] {
        &self.nodes
    }

    /// The number of nodes of the layout the queries walk.
    #[must_use]
    pub fn layout_nodes(&self) -> usize {
        match self.params.layout {
            BvhLayout::Binary => self.nodes.len(),
            BvhLayout::Wide4 => self.wide.len(),
            BvhLayout::Wide8 => self.wide8.len(),
        }
    }

    /// The instruction set the 8-wide walks use (what `Isa::Auto` resolved to on this
    /// CPU, or `Portable` where the one asked for is missing).
    #[must_use]
    pub fn isa(&self) -> Isa {
        self.kernel.isa()
    }

    /// Every finite primitive exactly once among `ids`.
    fn check_ids(&self, mut ids: Vec<u32>) -> Result<(), ValidationError> {
        ids.sort_unstable();
        let expected: Vec<u32> =
            (0..self.source.len() as u32).filter(|&i| self.source.is_finite(i)).collect();
        if ids == expected {
            return Ok(());
        }
        if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
            return Err(ValidationError::Structure(format!("primitive {} in two leaves", w[0])));
        }
        let missing = expected.iter().find(|e| ids.binary_search(e).is_err()).copied().unwrap_or(0);
        Err(ValidationError::Unreferenced(missing))
    }

    /// The binary layout: children inside parents, leaves tiling the primitive array.
    fn validate_binary(&self) -> Result<(), ValidationError> {
        let n = self.prims.len();
        let mut covered = vec![false; n];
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
        if max_depth != self.stats.depth {
            return Err(ValidationError::Structure(format!(
                "depth {max_depth}, recorded {}",
                self.stats.depth
            )));
        }
        self.check_ids(self.prims.iter().map(PackedPrim::id).collect())
    }

    /// A wide layout: child boxes inside their parent's, children after their parent,
    /// every leaf a run of blocks ending in its last, each block in one leaf, every block
    /// inside its leaf box, every primitive exactly once. `slots(i)` lists node `i`'s
    /// used slots as (box, child node or first block).
    fn validate_wide(
        &self,
        count: usize,
        slots: impl Fn(usize) -> Vec<(whitted_geom::Aabb, WideChild)>,
    ) -> Result<(), ValidationError> {
        let mut ids = Vec::with_capacity(self.finite);
        let mut seen_blocks = vec![false; self.blocks.len()];
        let mut stack = vec![(0usize, None::<whitted_geom::Aabb>, 0usize)];
        while let Some((i, parent_box, depth)) = stack.pop() {
            if i >= count {
                return Err(ValidationError::Structure(format!("wide node {i} out of range")));
            }
            if depth > MAX_DEPTH {
                return Err(ValidationError::Structure(format!("wide node {i} deeper than {MAX_DEPTH}")));
            }
            for (slot, (b, child)) in slots(i).into_iter().enumerate() {
                if let Some(p) = parent_box
                    && !p.contains_box(&b)
                {
                    return Err(ValidationError::Bounds {
                        node: i,
                        what: format!("wide child {slot} outside its parent's box"),
                    });
                }
                let first = match child {
                    WideChild::Node(c) if c <= i => {
                        return Err(ValidationError::Structure(format!(
                            "wide node {i}: child {c} not after it"
                        )));
                    }
                    WideChild::Node(c) => {
                        stack.push((c, Some(b), depth + 1));
                        continue;
                    }
                    WideChild::Leaf(first) => first,
                };
                for k in first.. {
                    let seen = seen_blocks
                        .get_mut(k)
                        .ok_or_else(|| ValidationError::Structure(format!("wide leaf reaches block {k}")))?;
                    if std::mem::replace(seen, true) {
                        return Err(ValidationError::Structure(format!("block {k} in two leaves")));
                    }
                    for id in self.blocks[k].ids() {
                        if !b.contains_box(&self.source.bounds(id)) {
                            return Err(ValidationError::Bounds {
                                node: i,
                                what: format!("primitive {id} outside its wide leaf"),
                            });
                        }
                        ids.push(id);
                    }
                    if self.blocks[k].is_last() {
                        break;
                    }
                }
            }
        }
        if let Some(k) = seen_blocks.iter().position(|s| !s) {
            return Err(ValidationError::Structure(format!("block {k} in no leaf")));
        }
        self.check_ids(ids)
    }

    /// The used slots of 4-wide node `i`, checking that a leaf's block count matches its run.
    fn slots4(&self, i: usize) -> Vec<(whitted_geom::Aabb, WideChild)> {
        let node = &self.wide[i];
        (0..4)
            .map(|slot| (node.child_bounds(slot), node.child(slot)))
            .filter(|(b, _)| !b.is_empty())
            .map(|(b, (child, count))| {
                let child = child as usize;
                let run_ok = count == 0
                    || (1..=count as usize).all(|k| {
                        self.blocks.get(child + k - 1).is_some_and(|x| x.is_last() == (k == count as usize))
                    });
                let c = match (count, run_ok) {
                    (0, _) => WideChild::Node(child),
                    (_, true) => WideChild::Leaf(child),
                    // A count that disagrees with the run: point past the blocks to fail.
                    (_, false) => WideChild::Leaf(usize::MAX),
                };
                (b, c)
            })
            .collect()
    }

    /// The used slots of 8-wide node `i`.
    fn slots8(&self, i: usize) -> Vec<(whitted_geom::Aabb, WideChild)> {
        let node = &self.wide8[i];
        (0..8)
            .map(|slot| (node.child_bounds(slot), node.child(slot)))
            .filter(|(b, _)| !b.is_empty())
            .map(|(b, r)| {
                let c = if r & wide8::LEAF != 0 {
                    WideChild::Leaf((r & !wide8::LEAF) as usize)
                } else {
                    WideChild::Node(r as usize)
                };
                (b, c)
            })
            .collect()
    }
}

/// What a wide node's slot points at.
#[derive(Clone, Copy)]
enum WideChild {
    Node(usize),
    Leaf(usize),
}

/// Statistics of the binary tree: the SAH cost as the expected node visits plus
/// primitive tests of a random ray (the same measure for every structure),
/// Σ_nodes S(n)/S(root) + Σ_leaves S(l)/S(root)·N_l.
///
/// In parallel over fixed runs of nodes whose sums are added in order, so the figures are
/// the same on any number of threads; on one thread this pass ran after the parallel
/// build (45 M instructions for the dragon's 517,787 nodes, with a vector of the leaves).
fn tree_stats(nodes: &[BvhNode], _params: &BvhParams, depth: usize) -> AccelStats {
    /// Nodes per run: enough for a task's work to outweigh its scheduling.
    const RUN: usize = 1 << 14;
    let root_area = nodes.first().map_or(0.0, |n| f64::from(n.bounds.surface_area()));
    let inv_root = if root_area > 0.0 { 1.0 / root_area } else { 0.0 };
    // Per run: the area sum, leaves, primitive references and the largest leaf.
    let runs: Vec<(f64, usize, usize, usize)> = nodes
        .par_chunks(RUN)
        .map(|run| {
            run.iter().fold((0.0, 0, 0, 0), |(sum, leaves, refs, largest), n| {
                let p = f64::from(n.bounds.surface_area()) * inv_root;
                if n.is_leaf() {
                    let count = n.count() as usize;
                    (sum + p * (1.0 + count as f64), leaves + 1, refs + count, largest.max(count))
                } else {
                    (sum + p, leaves, refs, largest)
                }
            })
        })
        .collect();
    let (sum, leaves, refs, largest) = runs
        .into_iter()
        .fold((0.0, 0, 0, 0), |(s, l, r, m), (s2, l2, r2, m2)| (s + s2, l + l2, r + r2, m.max(m2)));
    AccelStats {
        nodes: nodes.len(),
        leaves,
        depth,
        primitive_references: refs,
        max_leaf_primitives: largest,
        sah_cost: if root_area > 0.0 { sum } else { refs as f64 },
        ..AccelStats::default()
    }
}

impl crate::structure::Structure for Bvh {
    const KIND: AccelKind = AccelKind::Bvh;
    fn source(&self) -> &crate::PrimitiveSet {
        &self.source
    }
    fn build_stats(&self) -> &crate::AccelStats {
        &self.stats
    }
    fn closest_walk<C: crate::Counter>(&self, ray: &whitted_geom::Ray, c: &mut C) -> Option<crate::Hit> {
        self.closest(ray, c)
    }
    fn any_walk<C: crate::Counter>(&self, ray: &whitted_geom::Ray, c: &mut C) -> bool {
        self.any(ray, c)
    }
    fn closest_batch<C: crate::Counter>(
        &self,
        rays: &[whitted_geom::Ray],
        out: &mut [Option<crate::Hit>],
        c: &mut C,
    ) {
        self.closest_many(rays, out, c);
    }
    fn any_batch<C: crate::Counter>(&self, rays: &[whitted_geom::Ray], out: &mut [bool], c: &mut C) {
        self.any_many(rays, out, c);
    }
    fn check_invariants(&self) -> Result<(), crate::ValidationError> {
        self.check()
    }
}

/// The builder's reference to every finite primitive, in id order. Made in parallel into
/// one array, each thread writing its part in place, the primitives that are not finite
/// marked and taken out after (when there are any): collected as a filtered stream, the
/// parts were gathered and copied into a third array, and this step took a fifth of the
/// dragon's one-thread build, mostly faulting in and copying memory. With `huge`, the
/// array (28 MB for the dragon) is marked for huge pages before it is written
/// (`pages.rs`); with the binary nodes marked too, the dragon's `whitted info` takes
/// 21,222 page faults instead of 31,392.
fn references(prims: &PrimitiveSet, huge: bool) -> Vec<BuildPrim> {
    // Triangles come first among the ids (`PrimitiveSet::primitive`).
    let triangles = prims.triangle_count();
    let mut refs = crate::pages::with_capacity(prims.len(), huge);
    (0..prims.len() as u32)
        .into_par_iter()
        .map(|id| {
            if (id as usize) < triangles {
                BuildPrim::of_triangle(prims.triangle(id), id)
            } else {
                prims.finite_bounds_of(id).map_or(BuildPrim::DROPPED, |b| BuildPrim::new(&b, id))
            }
        })
        .collect_into_vec(&mut refs);
    if refs.par_iter().any(BuildPrim::is_dropped) {
        refs.retain(|p| !p.is_dropped());
    }
    refs
}

impl Bvh {
    /// Checks every structural invariant (see [`Accel::validate`]).
    fn check(&self) -> Result<(), ValidationError> {
        let n = self.finite;
        if self.binary_nodes > (2 * n).saturating_sub(1) {
            return Err(ValidationError::Structure(format!(
                "{} nodes for {n} primitives (at most 2n − 1)",
                self.binary_nodes
            )));
        }
        if self.stats.depth > MAX_DEPTH {
            return Err(ValidationError::Structure(format!(
                "depth {} over the limit {MAX_DEPTH}",
                self.stats.depth
            )));
        }
        if n == 0 {
            return if self.nodes.is_empty() && self.wide.is_empty() && self.wide8.is_empty() {
                Ok(())
            } else {
                Err(ValidationError::Structure("nodes without primitives".into()))
            };
        }
        match self.params.layout {
            BvhLayout::Binary => self.validate_binary(),
            BvhLayout::Wide4 => self.validate_wide(self.wide.len(), |i| self.slots4(i)),
            BvhLayout::Wide8 => self.validate_wide(self.wide8.len(), |i| self.slots8(i)),
        }
    }
}
