//! The 8-wide BVH: the binary SAH tree collapsed so that each node holds up to eight
//! children, tested against a ray in one pass of 8-lane SIMD (AVX2, `wide8_x86.rs`) or,
//! where the CPU has no AVX2, by the portable walk below. This is Embree's default layout
//! on AVX machines (Wald et al. 2014, "Embree: A Kernel Framework for Efficient CPU Ray
//! Tracing", ACM TOG 33(4); Áfra 2013, "Faster Incoherent Ray Traversal Using 8-Wide AVX
//! Instructions", which measures up to 25 % over 4-wide SSE).
//!
//! Children are visited in an order fixed per node and per ray octant at build time
//! (the octant-based child order of the compressed wide BVH: Ylitie, Karras & Laine 2017,
//! "Efficient Incoherent Ray Traversal on GPUs Through Compressed Wide BVHs", HPG; tinybvh's
//! BVH8_CPU stores it the same way), so a walk needs no data-dependent branch to order
//! the children it hits: it stores them all, far to near, and takes the nearest.

use super::block::{Block, LeafPrims, Leaves};
use super::collapse::wide_children;
use super::node::BvhNode;
use super::stable_rank::{descending, total_key};
use crate::counters::Counter;
use crate::pages;
use crate::primitive::LeafRay;
use crate::stack::Stack;
use glam::Vec3A;
use whitted_geom::aabb::SLAB_FAR_SCALE;
use whitted_geom::{Aabb, Ray, TriangleTest, Vec3};

/// The flag of a child reference that points at a leaf (its first block) rather than a node.
pub(crate) const LEAF: u32 = 1 << 31;

/// A node of eight children in structure-of-arrays form. 256 bytes, four cache lines:
/// - `bounds[2a]`, `bounds[2a + 1]`: the children's min and max on axis a (an unused
///   slot has min = +∞ and max = −∞, a box no ray hits);
/// - `child`: per slot a node index, or `LEAF` | the leaf's first block;
/// - `order`: per ray octant (bit a set when the direction is negative on axis a), the
///   slots as eight 4-bit fields, farthest first for a ray of that octant.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct Node8 {
    pub(super) bounds: [[f32; 8]; 6],
    pub(super) child: [u32; 8],
    pub(super) order: [u32; 8],
}

const _: () = assert!(std::mem::size_of::<Node8>() == 256);

impl Node8 {
    fn empty() -> Self {
        let (lo, hi) = ([f32::INFINITY; 8], [f32::NEG_INFINITY; 8]);
        Self { bounds: [lo, hi, lo, hi, lo, hi], child: [0; 8], order: [0x0123_4567; 8] }
    }

    /// The box of child `slot`.
    pub(crate) fn child_bounds(&self, slot: usize) -> Aabb {
        let b = &self.bounds;
        Aabb::new(
            Vec3::new(b[0][slot], b[2][slot], b[4][slot]),
            Vec3::new(b[1][slot], b[3][slot], b[5][slot]),
        )
    }

    /// The reference of child `slot`.
    pub(crate) fn child(&self, slot: usize) -> u32 {
        self.child[slot]
    }

    /// Fills the slots with `kids` (box, reference), in order of increasing surface area
    /// (so the walk that takes children in slot order from the top of its stack, the
    /// any-hit walk, opens the largest first), and sets the per-octant orders.
    fn fill(&mut self, kids: &mut [(Aabb, u32)]) {
        // Each area computed once (`sort_by` computed two per comparison).
        let area: [f32; 8] = std::array::from_fn(|s| kids.get(s).map_or(0.0, |k| k.0.surface_area()));
        // Increasing area is decreasing `!total_key` (the bitwise not reverses an integer
        // order); the unused slots take the least key, so they stay last, in order.
        let by_area =
            descending(&std::array::from_fn(|s| if s < kids.len() { !total_key(area[s]) } else { i32::MIN }));
        let unsorted: [(Aabb, u32); 8] =
            std::array::from_fn(|s| kids.get(s).copied().unwrap_or((Aabb::EMPTY, 0)));
        for (k, &s) in kids.iter_mut().zip(&by_area) {
            *k = unsorted[s];
        }
        let mut centres = [Vec3::ZERO; 8];
        for (slot, (b, r)) in kids.iter().enumerate() {
            let (lo, hi) = (b.min.to_array(), b.max.to_array());
            for axis in 0..3 {
                self.bounds[2 * axis][slot] = lo[axis];
                self.bounds[2 * axis + 1][slot] = hi[axis];
            }
            self.child[slot] = *r;
            centres[slot] = b.centroid();
        }
        let pack =
            |slots: &[usize; 8]| slots.iter().enumerate().fold(0, |o, (k, &s)| o | (s as u32) << (4 * k));
        let unused = 8 - kids.len();
        for octant in 0..4 {
            let dir = Vec3::new(sign(octant, 0), sign(octant, 1), sign(octant, 2));
            // Farthest along the octant's diagonal first; unused slots first of all: they
            // are never hit, so where they stand does not matter. A stable order of eight
            // keys computed once (`stable_rank.rs`).
            let key: [i32; 8] = std::array::from_fn(|s| {
                total_key(if s < kids.len() { centres[s].dot(dir) } else { f32::INFINITY })
            });
            let mut slots = descending(&key);
            self.order[octant] = pack(&slots);
            // The opposite octant (every sign flipped) has these keys negated: the used
            // slots in reverse, the unused still first (children of equal keys are taken
            // in the other order, which no result depends on).
            slots[unused..].reverse();
            self.order[7 - octant] = pack(&slots);
        }
    }
}

/// −1 when octant `octant` has a negative direction on `axis`, else +1.
fn sign(octant: usize, axis: usize) -> f32 {
    if octant >> axis & 1 == 1 { -1.0 } else { 1.0 }
}

/// Collapses the binary tree `nodes` (leaves over `prims`) into 8-wide nodes, depth
/// first, with the leaves' blocks. The root is node 0; a tree that is a single leaf gets
/// a root holding that leaf alone. With `huge`, the big arrays are written into memory
/// marked for huge pages (`pages.rs`).
pub(crate) fn collapse<P: LeafPrims + ?Sized>(
    nodes: &[BvhNode],
    prims: &P,
    huge: bool,
) -> (Vec<Node8>, Vec<Block>) {
    if nodes.is_empty() {
        return (Vec::new(), Vec::new());
    }
    if nodes[0].is_leaf() {
        let (mut n, mut blocks) = (Node8::empty(), Vec::new());
        let first = leaf(&nodes[0], prims, &mut blocks);
        n.fill(&mut [(nodes[0].bounds, first)]);
        return (vec![n], blocks);
    }
    // On one thread the parallel levels buy nothing and their parts are copied into their
    // parents' (twice for the deepest): 465–496 ms against 534–612 ms for the dragon's
    // whole build, three alternating runs. The arrays are the same either way.
    let levels = if rayon::current_num_threads() > 1 { PARALLEL_LEVELS } else { 0 };
    // The parts are the final arrays only when there is one; joined, they are copied into
    // new arrays and dropped, so only those are marked for huge pages.
    join_parts(emit_parallel(nodes, prims, 0, levels, huge && levels == 0), huge)
}

/// A piece of the collapsed tree, in depth-first order: wide nodes and blocks whose
/// references count from the piece's own first node and first block.
type Part = (Vec<Node8>, Vec<Block>);

/// The parts laid end to end, each reference moved by where its part lands, written in
/// parallel straight into the final arrays. (Joined level by level, every node and block
/// under the second parallel level was copied twice.)
fn join_parts(mut parts: Vec<Part>, huge: bool) -> (Vec<Node8>, Vec<Block>) {
    use rayon::prelude::*;
    if parts.len() == 1 {
        return parts.pop().unwrap_or_default();
    }
    let (mut node_starts, mut block_starts) =
        (Vec::with_capacity(parts.len()), Vec::with_capacity(parts.len()));
    let (mut node_total, mut block_total) = (0, 0);
    for (n, b) in &parts {
        node_starts.push(node_total);
        block_starts.push(block_total);
        node_total += n.len();
        block_total += b.len();
    }
    // The part holding global index g: the last whose start is at most g (parts with
    // nothing of the kind share their start with the next and are passed over).
    let part_of = |starts: &[usize], g: usize| starts.partition_point(|&s| s <= g) - 1;
    // Written in place into vectors made first (and marked for huge pages).
    let mut nodes = pages::with_capacity(node_total, huge);
    (0..node_total)
        .into_par_iter()
        .map(|g| {
            let k = part_of(&node_starts, g);
            let mut n = parts[k].0[g - node_starts[k]];
            n.child = n.child.map(|r| shift_ref(r, node_starts[k] as u32, block_starts[k] as u32));
            n
        })
        .collect_into_vec(&mut nodes);
    let mut blocks = pages::with_capacity(block_total, huge);
    (0..block_total)
        .into_par_iter()
        .map(|g| {
            let k = part_of(&block_starts, g);
            parts[k].1[g - block_starts[k]]
        })
        .collect_into_vec(&mut blocks);
    (nodes, blocks)
}

/// The wide levels below the root whose subtrees `collapse` writes in parallel (up to
/// 8 + 64 tasks). On one thread the collapse was an eighth of the dragon's build and ran
/// after the parallel part.
const PARALLEL_LEVELS: usize = 2;

/// A reference made relative to a subtree's own arrays, moved to where they land: node
/// references by `nodes`, leaf references by `blocks`. An unused slot (0: the root, which
/// is no node's child) stays 0.
fn shift_ref(r: u32, nodes: u32, blocks: u32) -> u32 {
    if r & LEAF != 0 {
        LEAF | ((r & !LEAF) + blocks)
    } else if r != 0 {
        r + nodes
    } else {
        0
    }
}

/// The subtree of wide nodes under binary interior node `i`, its root first, with its
/// blocks, each child's subtree written on its own task for `levels` more levels, as
/// parts in depth-first order: joined (`join_parts`), the arrays are those `emit` writes
/// on one thread, to the bit.
fn emit_parallel<P: LeafPrims + ?Sized>(
    nodes: &[BvhNode],
    prims: &P,
    i: usize,
    levels: usize,
    huge: bool,
) -> Vec<Part> {
    use rayon::prelude::*;
    if levels == 0 {
        // Sized from the binary subtree (its nodes are i .. the node after its last leaf,
        // its primitives those of its first to its last leaf), so the vectors do not grow
        // by copying (a fifth of the collapse's instructions, callgrind).
        let (mut first, mut last) = (i, i);
        while !nodes[first].is_leaf() {
            first += 1;
        }
        while !nodes[last].is_leaf() {
            last = nodes[last].offset() as usize;
        }
        let leaf_prims = nodes[last].offset() + nodes[last].count() - nodes[first].offset();
        let mut out = pages::with_capacity((last + 1 - i) / 6 + 4, huge);
        let mut blocks = pages::with_capacity(leaf_prims as usize / 3 + 4, huge);
        emit(nodes, prims, i, &mut out, &mut blocks);
        return vec![(out, blocks)];
    }
    let (slots, count) = wide_children(nodes, i, 8);
    let children: Vec<Vec<Part>> = slots[..count]
        .par_iter()
        .map(|&c| {
            if nodes[c].is_leaf() {
                let mut blocks = Vec::new();
                leaf(&nodes[c], prims, &mut blocks);
                vec![(Vec::new(), blocks)]
            } else {
                emit_parallel(nodes, prims, c, levels - 1, huge)
            }
        })
        .collect();
    // This node is a part of its own, first; its references count from it, so a child's
    // is the nodes and blocks of the parts before the child's.
    let (mut node_at, mut block_at) = (1u32, 0u32);
    let mut kids = [(Aabb::EMPTY, 0u32); 8];
    for (k, parts) in children.iter().enumerate() {
        let r = if nodes[slots[k]].is_leaf() { LEAF | block_at } else { node_at };
        kids[k] = (nodes[slots[k]].bounds, r);
        for (n, b) in parts {
            node_at += n.len() as u32;
            block_at += b.len() as u32;
        }
    }
    let mut me = Node8::empty();
    me.fill(&mut kids[..count]);
    let mut out = vec![(vec![me], Vec::new())];
    out.extend(children.into_iter().flatten());
    out
}

/// Appends binary leaf `node`'s blocks; returns its child reference.
fn leaf<P: LeafPrims + ?Sized>(node: &BvhNode, prims: &P, blocks: &mut Vec<Block>) -> u32 {
    let first = blocks.len() as u32;
    let start = node.offset() as usize;
    prims.push_leaf(start, node.count() as usize, blocks);
    LEAF | first
}

/// Writes the wide node for binary interior node `i` and its subtrees; returns its index.
fn emit<P: LeafPrims + ?Sized>(
    nodes: &[BvhNode],
    prims: &P,
    i: usize,
    out: &mut Vec<Node8>,
    blocks: &mut Vec<Block>,
) -> u32 {
    let me = out.len();
    out.push(Node8::empty());
    let (slots, count) = wide_children(nodes, i, 8);
    let mut kids = [(Aabb::EMPTY, 0u32); 8];
    for (k, &c) in slots[..count].iter().enumerate() {
        let b = &nodes[c];
        let r = if b.is_leaf() { leaf(b, prims, blocks) } else { emit(nodes, prims, c, out, blocks) };
        kids[k] = (b.bounds, r);
    }
    out[me].fill(&mut kids[..count]);
    me as u32
}

/// The instruction set a walk of the 8-wide tree uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Isa {
    /// The best this CPU has, detected once when the structure is built.
    #[default]
    Auto,
    /// Plain Rust, on any CPU.
    Portable,
    /// AVX2 and POPCNT (x86-64).
    Avx2,
    /// AVX-512 F and VL (x86-64): AVX2's walk with the hit children compressed by
    /// `vpcompressd` instead of a table.
    Avx512,
}

impl Isa {
    /// Every choice, in the order `--param bvh.isa` lists them.
    pub const ALL: [Isa; 4] = [Isa::Auto, Isa::Portable, Isa::Avx2, Isa::Avx512];

    /// The name used with `--param bvh.isa=`.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Auto => "auto",
            Self::Portable => "portable",
            Self::Avx2 => "avx2",
            Self::Avx512 => "avx512",
        }
    }

    /// Whether this CPU can run the instruction set.
    #[must_use]
    pub fn available(self) -> bool {
        match self {
            Self::Auto | Self::Portable => true,
            #[cfg(target_arch = "x86_64")]
            // BMI1, BMI2 and LZCNT come with AVX2 on every CPU that has it (Intel since
            // Haswell, AMD since Excavator), and are checked all the same.
            Self::Avx2 => {
                is_x86_feature_detected!("avx2")
                    && is_x86_feature_detected!("popcnt")
                    && is_x86_feature_detected!("bmi1")
                    && is_x86_feature_detected!("bmi2")
                    && is_x86_feature_detected!("lzcnt")
            }
            #[cfg(target_arch = "x86_64")]
            Self::Avx512 => {
                Self::Avx2.available()
                    && is_x86_feature_detected!("avx512f")
                    && is_x86_feature_detected!("avx512vl")
            }
            #[cfg(not(target_arch = "x86_64"))]
            Self::Avx2 | Self::Avx512 => false,
        }
    }

    /// The instruction sets this CPU can run, `Auto` excluded.
    #[must_use]
    pub fn supported() -> Vec<Isa> {
        Self::ALL.into_iter().filter(|i| *i != Self::Auto && i.available()).collect()
    }

    /// `Auto` made concrete: the widest available (see docs/accel.md for the measurement
    /// behind preferring AVX2's table over AVX-512's compress).
    #[must_use]
    pub fn resolve(self) -> Isa {
        match self {
            Self::Auto if Self::Avx2.available() => Self::Avx2,
            Self::Auto => Self::Portable,
            other => other,
        }
    }
}

impl std::str::FromStr for Isa {
    type Err = crate::ParamError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        crate::param_list::by_name(
            &Self::ALL,
            Self::name,
            s,
            &format!("one of {}", Self::ALL.map(Isa::name).join(", ")),
        )
    }
}

/// Stack entries: a node pushes at most 7 more than it pops, the wide tree is no deeper
/// than the binary one (`MAX_DEPTH`), and a push writes 8 lanes at once.
pub(super) const STACK: usize = 7 * super::MAX_DEPTH + 8;

/// The ray as the 8-wide walks use it: origin, 1/d for entry distances, 1/d·(1 + 2γ₃)
/// for exit distances (the conservative widening of Ize 2013, "Robust BVH Ray
/// Traversal", JCGT 2(2), eq. 6, applied once to the reciprocal rather than to every
/// t_far; the bound holds as well since it only adds one rounding of the product, as
/// Embree's robust mode does), the rows of a node's bounds holding each axis's entry and
/// exit planes, and the octant.
pub(super) struct Ray8 {
    pub(super) origin: [f32; 3],
    pub(super) inv: [f32; 3],
    pub(super) inv_far: [f32; 3],
    pub(super) near: [usize; 3],
    pub(super) far: [usize; 3],
    pub(super) t_min: f32,
    pub(super) octant: usize,
}

impl Ray8 {
    /// Prepares a valid ray (see [`Ray::is_valid`]): the same reciprocal, signs and t_min
    /// as [`BoxRay::new`](whitted_geom::aabb::BoxRay::new), made from the ray because the
    /// walks keep no `BoxRay` (the leaf tests take a [`LeafRay`]): read from a query's
    /// `BoxRay`, kept in memory beside it, they took 6 to 32 more instructions a ray
    /// (callgrind, the bunny's ray sets). The walk has checked the ray, so t_min needs no
    /// NaN for an invalid one, and the three reciprocals are one 4-lane division.
    #[inline(always)]
    pub(super) fn new(ray: &Ray) -> Self {
        // IEEE division: each lane is the scalar 1/d of `BoxRay::new`.
        let inv = Vec3A::from(ray.dir).recip().to_array();
        let neg = ray.dir.to_array().map(|x| usize::from(x.is_sign_negative()));
        Self {
            origin: ray.origin.to_array(),
            inv,
            inv_far: inv.map(|i| i * SLAB_FAR_SCALE),
            near: [neg[0], 2 + neg[1], 4 + neg[2]],
            far: [1 - neg[0], 3 - neg[1], 5 - neg[2]],
            t_min: ray.t_min,
            octant: neg[0] | neg[1] << 1 | neg[2] << 2,
        }
    }

    /// The entry distance of child `slot` and whether it is hit within [t_min, t_max].
    /// The operations and their order are those of the SIMD walks, lane for lane: a NaN
    /// slab value (0·∞) is dropped because the accumulated bound is the second operand.
    #[inline(always)]
    fn hit(&self, n: &Node8, slot: usize, t_max: f32) -> (f32, bool) {
        let b = &n.bounds;
        let mut t_near = self.t_min;
        let mut t_far = t_max;
        for a in (0..3).rev() {
            let near = (b[self.near[a]][slot] - self.origin[a]) * self.inv[a];
            let far = (b[self.far[a]][slot] - self.origin[a]) * self.inv_far[a];
            t_near = if near > t_near { near } else { t_near };
            t_far = if far < t_far { far } else { t_far };
        }
        (t_near, t_near <= t_far)
    }
}

/// The portable walk of the 8-wide tree. `ORDERED` walks find the closest hit: children
/// are pushed far to near with their entry distances, and a popped child beyond the
/// closest hit so far is skipped; unordered walks (any hit) keep no distances. `NEAR`
/// walks take children near to far by the node's order for the ray's octant (every
/// closest-hit walk, and the any-hit walk of rays without an end: `traverse::near_first`),
/// the others in slot order. The SIMD walks visit the same nodes in the same order.
///
/// The ray is prepared here, not by the caller (an invalid ray meets nothing).
pub(super) fn walk<C: Counter, L: Leaves<C>, const ORDERED: bool, const NEAR: bool>(
    nodes: &[Node8],
    blocks: &[Block],
    r: &Ray,
    test: TriangleTest,
    v: &mut L,
    c: &mut C,
) {
    if nodes.is_empty() || !r.is_valid() {
        return;
    }
    let q = &LeafRay::new(r, test);
    let ray = Ray8::new(r);
    let mut stack: Stack<(u32, f32), STACK> = Stack::new();
    let mut current = 0u32;
    loop {
        if current & LEAF != 0 {
            if v.leaf(blocks, (current & !LEAF) as usize, q, c) {
                return;
            }
        } else {
            c.node();
            let n = &nodes[current as usize];
            let order = if NEAR { n.order[ray.octant] } else { 0x7654_3210 };
            let mut next = None;
            for k in 0..8 {
                let slot = (order >> (4 * k) & 15) as usize;
                let (t, hit) = ray.hit(n, slot, v.t_max());
                if hit {
                    if let Some(e) = next {
                        stack.push(e);
                    }
                    next = Some((n.child[slot], t));
                }
            }
            if let Some((child, _)) = next {
                current = child;
                continue;
            }
        }
        loop {
            let Some((child, t)) = stack.pop() else { return };
            if !ORDERED || t <= v.t_max() {
                current = child;
                break;
            }
        }
    }
}

/// The portable batch walk: each ray of `rays` walked on its own with a visitor made by
/// `make`, handed to `done` with the ray's index.
#[inline(always)]
pub(super) fn batch<C: Counter, L: Leaves<C>, const ORDERED: bool, const NEAR: bool>(
    nodes: &[Node8],
    blocks: &[Block],
    rays: &[Ray],
    test: TriangleTest,
    make: impl Fn(&Ray) -> L,
    mut done: impl FnMut(usize, &L),
    c: &mut C,
) {
    for (i, r) in rays.iter().enumerate() {
        let mut v = make(r);
        walk::<C, L, ORDERED, NEAR>(nodes, blocks, r, test, &mut v, c);
        done(i, &v);
    }
}

/// Where the CPU is not x86-64, every 8-wide tree takes the portable walk.
#[cfg(not(target_arch = "x86_64"))]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct PortableKernel;

#[cfg(not(target_arch = "x86_64"))]
impl PortableKernel {
    pub(super) fn new(_isa: Isa) -> Self {
        Self
    }
    pub(super) fn isa(self) -> Isa {
        Isa::Portable
    }
    #[inline(always)]
    pub(super) fn walk<C: Counter, L: Leaves<C>, const ORDERED: bool, const NEAR: bool>(
        self,
        nodes: &[Node8],
        blocks: &[Block],
        ray: &Ray,
        test: TriangleTest,
        v: &mut L,
        c: &mut C,
    ) {
        walk::<C, L, ORDERED, NEAR>(nodes, blocks, ray, test, v, c)
    }
    /// Each ray of `rays` walked on its own (see the x86 kernel's batch walk).
    #[inline(always)]
    #[allow(clippy::too_many_arguments, reason = "the batch walk's own arguments and the kernel")]
    pub(super) fn batch<C: Counter, L: Leaves<C>, const ORDERED: bool, const NEAR: bool>(
        self,
        nodes: &[Node8],
        blocks: &[Block],
        rays: &[Ray],
        test: TriangleTest,
        make: impl Fn(&Ray) -> L,
        done: impl FnMut(usize, &L),
        c: &mut C,
    ) {
        batch::<C, L, ORDERED, NEAR>(nodes, blocks, rays, test, make, done, c);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::primitive::PrimitiveSet;
    use std::sync::Arc;
    use whitted_geom::{Sphere, TriangleTest};

    /// `n` random small triangles (some with −0 coordinates) and 40 spheres.
    fn scattered(n: u32) -> Arc<PrimitiveSet> {
        let mut set = PrimitiveSet::new(TriangleTest::Watertight);
        let mut seed = 7u32;
        let mut next = || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / (1 << 24) as f32
        };
        let mut positions = Vec::new();
        for t in 0..n {
            let mut c = Vec3::new(next(), next(), next()) * 10.0;
            if t % 7 == 0 {
                c.y = if t % 2 == 0 { -0.0 } else { 0.0 };
            }
            positions.extend([c, c + Vec3::new(next(), 0.0, 0.1), c + Vec3::new(0.0, next(), 0.2)]);
        }
        let indices: Vec<[u32; 3]> = (0..n).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
        set.add_mesh(&positions, &indices).unwrap();
        for k in 0..40 {
            set.add_sphere(Sphere::new(Vec3::splat(k as f32 * 0.25), 0.1)).unwrap();
        }
        Arc::new(set)
    }

    #[test]
    fn the_tree_is_the_same_on_any_number_of_threads() {
        // Enough primitives for the parallel binning (64 Ki) and the parallel subtrees.
        let set = scattered(70_000);
        let build = |threads| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| super::super::Bvh::new(set.clone(), &super::super::BvhParams::default()))
        };
        let one = build(1);
        for threads in [2, 3] {
            let many = build(threads);
            assert!(many.wide8 == one.wide8, "nodes differ on {threads} threads");
            assert!(many.blocks == one.blocks, "blocks differ on {threads} threads");
        }
    }

    #[test]
    fn the_avx2_build_makes_the_portable_builds_tree() {
        // The binning and partition loops of `binning_x86.rs` against build.rs's, on
        // nodes large enough for two bin sets and the parallel binning (64 Ki).
        if !Isa::Avx2.available() {
            return;
        }
        let set = scattered(70_000);
        let params = |isa| super::super::BvhParams { isa, ..Default::default() };
        let portable = super::super::Bvh::new(set.clone(), &params(Isa::Portable));
        let avx2 = super::super::Bvh::new(set.clone(), &params(Isa::Avx2));
        assert!(avx2.wide8 == portable.wide8, "nodes differ");
        assert!(avx2.blocks == portable.blocks, "blocks differ");
        let binary = |isa| super::super::BvhParams { layout: super::super::BvhLayout::Binary, ..params(isa) };
        let (a, b) = (
            super::super::Bvh::new(set.clone(), &binary(Isa::Portable)),
            super::super::Bvh::new(set, &binary(Isa::Avx2)),
        );
        assert!(a.nodes() == b.nodes(), "binary nodes differ");
        assert!(a.prims == b.prims, "leaf order differs");
    }

    #[test]
    fn blocks_packed_from_the_source_are_those_of_the_packed_array() {
        // The 8-wide build packs its leaves from the references and the primitive set;
        // collapsing the binary layout's packed array must give the same arrays.
        let prims = scattered(3000);
        let binary =
            super::super::BvhParams { layout: super::super::BvhLayout::Binary, ..Default::default() };
        let b = super::super::Bvh::new(prims.clone(), &binary);
        let w = super::super::Bvh::new(prims, &super::super::BvhParams::default());
        let (nodes, blocks) = collapse(b.nodes(), b.prims.as_slice(), false);
        assert!(nodes == w.wide8, "nodes differ");
        assert!(blocks == w.blocks, "blocks differ");
    }

    #[test]
    fn the_parallel_collapse_writes_what_the_serial_one_writes() {
        // A mesh big enough for several wide levels, with spheres mixed in.
        let params =
            super::super::BvhParams { layout: super::super::BvhLayout::Binary, ..Default::default() };
        let bvh = super::super::Bvh::new(scattered(6000), &params);
        let (nodes, prims) = (bvh.nodes(), bvh.prims.as_slice());
        let (mut serial, mut serial_blocks) = (Vec::new(), Vec::new());
        emit(nodes, prims, 0, &mut serial, &mut serial_blocks);
        for levels in 0..=3 {
            let (par, par_blocks) = join_parts(emit_parallel(nodes, prims, 0, levels, false), false);
            assert!(serial.len() > 64 * 8, "too small a tree: {} nodes", serial.len());
            assert!(par == serial, "nodes differ at {levels} parallel levels");
            assert!(par_blocks == serial_blocks, "blocks differ at {levels} parallel levels");
        }
    }
}
