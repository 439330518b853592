//! The 4-wide BVH: the binary SAH tree collapsed so that each node holds up to four
//! children, whose boxes are tested against a ray in one pass of 4-lane SIMD (glam's
//! `Vec4`, SSE on x86-64). This is the layout Embree traverses (Wald, Benthin & Boulos
//! 2008, "Getting Rid of Packets", §3; Dammertz et al. 2008, "Shallow Bounding Volume
//! Hierarchies for Fast SIMD Ray Tracing of Incoherent Rays").

use super::node::BvhNode;
use crate::counters::Counter;
use crate::packed::{PackedPrim, closer};
use crate::primitive::{Hit, RayQuery};
use crate::stack::Stack;
use glam::{BVec4A, Vec4};
use whitted_geom::aabb::SLAB_FAR_SCALE;
use whitted_geom::{Aabb, Sphere, Triangle4, TriangleTest, Vec3};

/// A leaf's primitives in groups the leaf test takes at once: up to four triangles in SIMD
/// form, or one sphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Block {
    /// Up to four triangles and their ids.
    Triangles(Triangle4, [u32; 4]),
    /// A sphere and its id.
    Sphere(Sphere, u32),
}

impl Block {
    /// The ids of the primitives in the block.
    pub fn ids(&self) -> impl Iterator<Item = u32> + '_ {
        let (ids, n): (&[u32], usize) = match self {
            Self::Triangles(t, ids) => (ids, t.count()),
            Self::Sphere(_, id) => (std::slice::from_ref(id), 1),
        };
        ids[..n].iter().copied()
    }

    /// Every hit in the block within [t_min, t_max], as `visit(hit)`; `visit` returns
    /// whether to stop, and so does this.
    #[inline(always)]
    fn hits<C: Counter>(
        &self,
        q: &RayQuery,
        t_max: f32,
        c: &mut C,
        mut visit: impl FnMut(Hit) -> bool,
    ) -> bool {
        match self {
            Self::Triangles(t, ids) => {
                for _ in 0..t.count() {
                    c.primitive();
                }
                match q.test() {
                    TriangleTest::Watertight => {
                        let (mut mask, hits) = q.watertight().intersect4(t, t_max);
                        while mask != 0 {
                            let i = mask.trailing_zeros() as usize;
                            mask &= mask - 1;
                            let h = hits[i];
                            if visit(Hit { t: h.t, u: h.u, v: h.v, prim: ids[i] }) {
                                return true;
                            }
                        }
                        false
                    }
                    TriangleTest::MollerTrumbore => (0..t.count()).any(|i| {
                        let [p0, p1, p2] = t.triangle(i);
                        q.triangle(p0, p1, p2, t_max)
                            .is_some_and(|(t, u, v)| visit(Hit { t, u, v, prim: ids[i] }))
                    }),
                }
            }
            Self::Sphere(s, id) => {
                c.primitive();
                q.sphere(s, t_max).is_some_and(|t| visit(Hit { t, u: 0.0, v: 0.0, prim: *id }))
            }
        }
    }
}

/// Groups a leaf's primitives into blocks: its triangles four at a time, in order, then
/// its spheres.
fn blocks_of(prims: &[PackedPrim], out: &mut Vec<Block>) {
    let tris: Vec<([Vec3; 3], u32)> = prims
        .iter()
        .filter_map(|p| match *p {
            PackedPrim::Triangle(t, id) => Some((t, id)),
            PackedPrim::Sphere(..) => None,
        })
        .collect();
    for chunk in tris.chunks(4) {
        let verts: Vec<[Vec3; 3]> = chunk.iter().map(|(t, _)| *t).collect();
        let mut ids = [u32::MAX; 4];
        for (slot, (_, id)) in chunk.iter().enumerate() {
            ids[slot] = *id;
        }
        out.push(Block::Triangles(Triangle4::new(&verts), ids));
    }
    for p in prims {
        if let PackedPrim::Sphere(s, id) = *p {
            out.push(Block::Sphere(s, id));
        }
    }
}

/// A node of four children in structure-of-arrays form: the children's box coordinates
/// as six 4-lane vectors, then per child its node index (interior) or first block (leaf),
/// and its block count (0 for an interior child). An unused slot has an empty
/// box (min = +∞, max = −∞), which no ray hits. 128 bytes: two cache lines.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct Node4 {
    /// min x, max x, min y, max y, min z, max z of the four children.
    bounds: [Vec4; 6],
    child: [u32; 4],
    count: [u32; 4],
}

const _: () = assert!(std::mem::size_of::<Node4>() == 128);

impl Node4 {
    fn empty() -> Self {
        let (lo, hi) = (Vec4::INFINITY, Vec4::NEG_INFINITY);
        Self { bounds: [lo, hi, lo, hi, lo, hi], child: [0; 4], count: [0; 4] }
    }

    fn set(&mut self, slot: usize, b: &Aabb, child: u32, count: u32) {
        for axis in 0..3 {
            self.bounds[2 * axis][slot] = b.min[axis];
            self.bounds[2 * axis + 1][slot] = b.max[axis];
        }
        self.child[slot] = child;
        self.count[slot] = count;
    }

    /// The box of child `slot`.
    #[must_use]
    pub fn child_bounds(&self, slot: usize) -> Aabb {
        let b = &self.bounds;
        Aabb::new(
            glam::Vec3::new(b[0][slot], b[2][slot], b[4][slot]),
            glam::Vec3::new(b[1][slot], b[3][slot], b[5][slot]),
        )
    }

    /// (node index or first block, block count) of child `slot`; count 0 is an interior
    /// child (or an unused slot, whose box is empty).
    #[must_use]
    pub fn child(&self, slot: usize) -> (u32, u32) {
        (self.child[slot], self.count[slot])
    }
}

/// Collapses the binary tree `nodes` (leaves over `prims`) into 4-wide nodes, depth
/// first: each wide node takes a binary node's children and keeps opening the interior
/// child of largest surface area until it holds four (the SAH-guided collapse of Wald et
/// al. 2008). Returns the nodes and the leaves' blocks.
pub fn collapse(nodes: &[BvhNode], prims: &[PackedPrim]) -> (Vec<Node4>, Vec<Block>) {
    let mut out = Vec::with_capacity(nodes.len() / 2 + 1);
    let mut blocks = Vec::with_capacity(prims.len() / 2 + 1);
    if nodes.is_empty() {
        return (out, blocks);
    }
    if nodes[0].is_leaf() {
        let mut n = Node4::empty();
        let (first, count) = leaf_blocks(&nodes[0], prims, &mut blocks);
        n.set(0, &nodes[0].bounds, first, count);
        out.push(n);
        return (out, blocks);
    }
    emit(nodes, prims, 0, &mut out, &mut blocks);
    (out, blocks)
}

/// Appends the blocks of binary leaf `leaf`; returns (first block, block count).
fn leaf_blocks(leaf: &BvhNode, prims: &[PackedPrim], blocks: &mut Vec<Block>) -> (u32, u32) {
    let first = blocks.len();
    let start = leaf.offset() as usize;
    blocks_of(&prims[start..start + leaf.count() as usize], blocks);
    (first as u32, (blocks.len() - first) as u32)
}

/// The binary children of interior node `i`.
fn children(nodes: &[BvhNode], i: usize) -> [usize; 2] {
    [i + 1, nodes[i].offset() as usize]
}

/// Writes the wide node for binary interior node `i` and its subtrees; returns its index.
fn emit(
    nodes: &[BvhNode],
    prims: &[PackedPrim],
    i: usize,
    out: &mut Vec<Node4>,
    blocks: &mut Vec<Block>,
) -> u32 {
    let mut slots: Vec<usize> = children(nodes, i).to_vec();
    while slots.len() < 4 {
        let open = slots
            .iter()
            .enumerate()
            .filter(|&(_, &c)| !nodes[c].is_leaf())
            .max_by(|a, b| nodes[*a.1].bounds.surface_area().total_cmp(&nodes[*b.1].bounds.surface_area()))
            .map(|(k, _)| k);
        let Some(k) = open else { break };
        let c = slots.remove(k);
        let [l, r] = children(nodes, c);
        slots.insert(k, r);
        slots.insert(k, l);
    }
    let me = out.len();
    out.push(Node4::empty());
    let mut node = Node4::empty();
    for (slot, &c) in slots.iter().enumerate() {
        let b = &nodes[c];
        if b.is_leaf() {
            let (first, count) = leaf_blocks(b, prims, blocks);
            node.set(slot, &b.bounds, first, count);
        } else {
            let index = emit(nodes, prims, c, out, blocks);
            node.set(slot, &b.bounds, index, 0);
        }
    }
    out[me] = node;
    me as u32
}

/// A ray prepared for 4-wide box tests: origin, 1/d and the ray interval in all lanes,
/// and per axis which of min and max is entered first.
struct Ray4 {
    origin: [Vec4; 3],
    inv: [Vec4; 3],
    neg: [usize; 3],
    t_min: Vec4,
}

impl Ray4 {
    fn new(q: &RayQuery) -> Self {
        let (o, inv) = (q.boxes.origin, q.boxes.inv_dir);
        Self {
            origin: [Vec4::splat(o.x), Vec4::splat(o.y), Vec4::splat(o.z)],
            inv: [Vec4::splat(inv.x), Vec4::splat(inv.y), Vec4::splat(inv.z)],
            neg: q.boxes.dir_is_neg,
            t_min: Vec4::splat(q.boxes.t_min),
        }
    }

    /// The slab test of four boxes at once: the entry distances and the lanes hit within
    /// [t_min, t_max]. As in the scalar test (`BoxRay`), the plane entered first is chosen
    /// by the direction's sign, NaN lanes (0·∞, an origin on a parallel slab's plane) are
    /// dropped because the accumulated bound is always the second operand of max/min, and
    /// t_far is widened by 1 + 2γ₃ (Ize 2013).
    #[inline(always)]
    fn hit(&self, n: &Node4, t_max: f32) -> (Vec4, u32) {
        let b = &n.bounds;
        let near = |axis: usize| (b[2 * axis + (self.neg[axis] & 1)] - self.origin[axis]) * self.inv[axis];
        let far = |axis: usize| (b[2 * axis + 1 - (self.neg[axis] & 1)] - self.origin[axis]) * self.inv[axis];
        let t_near = near(0).max(near(1).max(near(2).max(self.t_min)));
        let t_far = (far(0) * SLAB_FAR_SCALE)
            .min((far(1) * SLAB_FAR_SCALE).min((far(2) * SLAB_FAR_SCALE).min(Vec4::splat(t_max))));
        let mask: BVec4A = t_near.cmple(t_far);
        (t_near, mask.bitmask())
    }
}

/// What a walk does at a leaf: returns true to stop.
pub(super) trait Leaves<C: Counter> {
    fn leaf(&mut self, blocks: &[Block], q: &RayQuery, c: &mut C) -> bool;
    fn t_max(&self) -> f32;
}

/// Finds the closest hit.
pub(super) struct Closest {
    pub best: Option<Hit>,
    pub t_max: f32,
}

impl<C: Counter> Leaves<C> for Closest {
    #[inline(always)]
    fn leaf(&mut self, blocks: &[Block], q: &RayQuery, c: &mut C) -> bool {
        for b in blocks {
            let (best, t_max) = (&mut self.best, &mut self.t_max);
            b.hits(q, *t_max, c, |h| {
                if closer(&h, best) {
                    *t_max = h.t;
                    *best = Some(h);
                }
                false
            });
        }
        false
    }
    #[inline(always)]
    fn t_max(&self) -> f32 {
        self.t_max
    }
}

/// Stops at the first hit.
pub(super) struct Any {
    pub t_max: f32,
    pub found: bool,
}

impl<C: Counter> Leaves<C> for Any {
    #[inline(always)]
    fn leaf(&mut self, blocks: &[Block], q: &RayQuery, c: &mut C) -> bool {
        self.found = blocks.iter().any(|b| b.hits(q, self.t_max, c, |_| true));
        self.found
    }
    #[inline(always)]
    fn t_max(&self) -> f32 {
        self.t_max
    }
}

/// Stack entries: at most 3 per level (4 children, one visited at once) and 64 levels.
const STACK: usize = 3 * 64 + 4;

/// A pushed child: node index or first primitive, primitive count (0: interior), entry t.
#[derive(Clone, Copy)]
struct Entry {
    child: u32,
    count: u32,
    t: f32,
}

/// Walks the wide tree front to back: at each node the children hit are sorted by entry
/// distance, the nearest is visited next and the others are pushed farthest first; a
/// popped child whose entry lies beyond the closest hit so far is skipped.
#[inline(always)]
pub(super) fn walk<C: Counter, L: Leaves<C>>(
    nodes: &[Node4],
    blocks: &[Block],
    q: &RayQuery,
    v: &mut L,
    c: &mut C,
) {
    if nodes.is_empty() {
        return;
    }
    let ray = Ray4::new(q);
    let mut stack: Stack<Entry, STACK> = Stack::new();
    let mut current = Entry { child: 0, count: 0, t: 0.0 };
    loop {
        if current.count > 0 {
            let first = current.child as usize;
            if v.leaf(&blocks[first..first + current.count as usize], q, c) {
                return;
            }
        } else {
            c.node();
            let node = &nodes[current.child as usize];
            let (t_near, mask) = ray.hit(node, v.t_max());
            // An array, not a `Vec4`: indexing a `Vec4` by a run-time lane is a `match`
            // compiled to a jump table, an indirect branch that mispredicted on more than
            // half of the calls (callgrind --branch-sim, incoherent rays).
            let t_near = t_near.to_array();
            if mask != 0 {
                let entry =
                    |slot: usize| Entry { child: node.child[slot], count: node.count[slot], t: t_near[slot] };
                let first = mask.trailing_zeros() as usize;
                let rest = mask & (mask - 1);
                if rest == 0 {
                    // One child hit: no ordering to do.
                    current = entry(first);
                    continue;
                }
                let second = rest.trailing_zeros() as usize;
                if rest & (rest - 1) == 0 {
                    // Two children: the nearer next, the other on the stack.
                    let (a, b) = (entry(first), entry(second));
                    let (near, far) = if a.t <= b.t { (a, b) } else { (b, a) };
                    stack.push(far);
                    current = near;
                    continue;
                }
                // Three or four: an insertion sort, nearest first.
                let mut hit = [entry(first); 4];
                let mut n = 1;
                let mut m = rest;
                while m != 0 {
                    let e = entry(m.trailing_zeros() as usize);
                    m &= m - 1;
                    let mut k = n;
                    while k > 0 && hit[k - 1].t > e.t {
                        hit[k] = hit[k - 1];
                        k -= 1;
                    }
                    hit[k] = e;
                    n += 1;
                }
                for e in hit[1..n].iter().rev() {
                    stack.push(*e);
                }
                current = hit[0];
                continue;
            }
        }
        loop {
            let Some(next) = stack.pop() else { return };
            if next.t <= v.t_max() {
                current = next;
                break;
            }
        }
    }
}
