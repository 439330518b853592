//! Leaf blocks, the form in which the wide layouts keep their leaves' primitives, and the
//! one leaf visitor every wide walk calls: closest hit or any hit.
//!
//! A leaf is a run of consecutive blocks, the last of which is marked, so a node's child
//! reference needs only the first block's index (the "Triangle4" leaves of Wald et al.
//! 2014, "Embree: A Kernel Framework for Efficient CPU Ray Tracing", ACM TOG 33(4)).

use super::build_prim::BuildPrim;
use crate::counters::Counter;
use crate::packed::{PackedPrim, closer};
use crate::primitive::{Hit, LeafRay, PrimitiveSet};
use whitted_geom::{Sphere, Triangle4, TriangleTest, Vec3};

/// What a block holds: up to four triangles in SIMD form, or one sphere, and whether the
/// block ends its leaf. The flag sits in each variant, where it fills the padding after
/// the tag: beside the enum it made a block 208 bytes, and a block at a random 16-byte
/// offset met 4.25 cache lines on average; in the variants it is 192, three lines exactly
/// at the block's 64-byte alignment.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Prims {
    /// Up to four triangles and their ids.
    Triangles { tris: Triangle4, ids: [u32; 4], last: bool },
    /// A sphere and its id.
    Sphere { sphere: Sphere, id: u32, last: bool },
}

/// A group of primitives the leaf test takes at once.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(align(64))]
pub(crate) struct Block {
    prims: Prims,
}

const _: () = assert!(size_of::<Block>() == 192);

impl Block {
    /// The ids of the primitives in the block.
    pub(crate) fn ids(&self) -> impl Iterator<Item = u32> + '_ {
        let (ids, n): (&[u32], usize) = match &self.prims {
            Prims::Triangles { tris, ids, .. } => (ids, tris.count()),
            Prims::Sphere { id, .. } => (std::slice::from_ref(id), 1),
        };
        ids[..n].iter().copied()
    }

    /// Whether this is the last block of its leaf.
    #[inline(always)]
    pub(crate) fn is_last(&self) -> bool {
        match self.prims {
            Prims::Triangles { last, .. } | Prims::Sphere { last, .. } => last,
        }
    }

    fn mark_last(&mut self) {
        match &mut self.prims {
            Prims::Triangles { last, .. } | Prims::Sphere { last, .. } => *last = true,
        }
    }

    /// Every hit in the block within [t_min, t_max], as `visit(hit)`; `visit` returns
    /// whether to stop, and so does this.
    #[inline(always)]
    fn hits<C: Counter>(
        &self,
        q: &LeafRay,
        t_max: f32,
        c: &mut C,
        mut visit: impl FnMut(Hit) -> bool,
    ) -> bool {
        match &self.prims {
            Prims::Triangles { tris: t, ids, .. } => {
                for _ in 0..t.count() {
                    c.primitive();
                }
                match q.test() {
                    TriangleTest::Watertight => {
                        let (mut mask, hits) = q.watertight().intersect4(t, t_max);
                        while mask != 0 {
                            let i = mask.trailing_zeros() as usize;
                            mask &= mask - 1;
                            let h = hits.lane(i);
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
            Prims::Sphere { sphere: s, id, .. } => {
                c.primitive();
                q.sphere(s, t_max).is_some_and(|t| visit(Hit { t, u: 0.0, v: 0.0, prim: *id }))
            }
        }
    }
}

/// Appends a leaf's primitives as blocks: its triangles four at a time, in order, then its
/// spheres; the final block is marked as the leaf's last. Returns the number appended.
pub(crate) fn push_leaf(prims: &[PackedPrim], out: &mut Vec<Block>) -> usize {
    push_leaf_from(prims.iter().copied(), out)
}

/// [`push_leaf`] for primitives made as they are read (`prims` is read once, and once more
/// only when the leaf holds a sphere).
pub(crate) fn push_leaf_from(prims: impl Iterator<Item = PackedPrim> + Clone, out: &mut Vec<Block>) -> usize {
    let first = out.len();
    let mut tris = [[Vec3::ZERO; 3]; 4];
    let mut ids = [u32::MAX; 4];
    let mut n = 0;
    let mut spheres = false;
    for p in prims.clone() {
        match p {
            PackedPrim::Triangle(t, id) => {
                tris[n] = t;
                ids[n] = id;
                n += 1;
                if n == 4 {
                    out.push(Block {
                        prims: Prims::Triangles { tris: Triangle4::new(&tris), ids, last: false },
                    });
                    ids = [u32::MAX; 4];
                    n = 0;
                }
            }
            PackedPrim::Sphere(..) => spheres = true,
        }
    }
    if n > 0 {
        out.push(Block { prims: Prims::Triangles { tris: Triangle4::new(&tris[..n]), ids, last: false } });
    }
    if spheres {
        for p in prims {
            if let PackedPrim::Sphere(s, id) = p {
                out.push(Block { prims: Prims::Sphere { sphere: s, id, last: false } });
            }
        }
    }
    if out.len() > first
        && let Some(b) = out.last_mut()
    {
        b.mark_last();
    }
    out.len() - first
}

/// Where a collapse reads the primitives of its binary leaves: the packed primitives in
/// leaf order, or the builder's references and the set they point into.
pub(crate) trait LeafPrims: Sync {
    /// The number of leaf primitives.
    fn len(&self) -> usize;
    /// Appends the blocks of leaf primitives `start .. start + count` (see [`push_leaf`]);
    /// returns the number appended.
    fn push_leaf(&self, start: usize, count: usize, out: &mut Vec<Block>) -> usize;
}

impl LeafPrims for [PackedPrim] {
    fn len(&self) -> usize {
        <[PackedPrim]>::len(self)
    }
    fn push_leaf(&self, start: usize, count: usize, out: &mut Vec<Block>) -> usize {
        push_leaf(&self[start..start + count], out)
    }
}

/// The leaf primitives as the builder leaves them, packed as the blocks are written, so
/// the wide layouts need no packed array of their own (35 MB for the dragon, made, paged
/// in and dropped again in every build).
pub(crate) struct SourcePrims<'a> {
    /// The references in leaf order.
    pub refs: &'a [BuildPrim],
    /// The primitives they refer to.
    pub set: &'a PrimitiveSet,
}

impl LeafPrims for SourcePrims<'_> {
    fn len(&self) -> usize {
        self.refs.len()
    }
    fn push_leaf(&self, start: usize, count: usize, out: &mut Vec<Block>) -> usize {
        let refs = &self.refs[start..start + count];
        let triangles = self.set.triangle_count();
        if refs.iter().all(|r| (r.id() as usize) < triangles) {
            return push_triangles(refs, self.set, out);
        }
        push_leaf_from(refs.iter().map(|r| PackedPrim::new(self.set, r.id())), out)
    }
}

/// [`push_leaf`] for a leaf of triangles only, read straight from the set: the blocks
/// `push_leaf_from` makes of them (four at a time, in order, the last marked; tested),
/// without a `PackedPrim` per triangle and the match on its kind.
fn push_triangles(refs: &[BuildPrim], set: &PrimitiveSet, out: &mut Vec<Block>) -> usize {
    let first = out.len();
    for four in refs.chunks(4) {
        let mut tris = [[Vec3::ZERO; 3]; 4];
        let mut ids = [u32::MAX; 4];
        for (k, r) in four.iter().enumerate() {
            (tris[k], ids[k]) = (set.triangle(r.id()), r.id());
        }
        let tris = Triangle4::new(&tris[..four.len()]);
        out.push(Block { prims: Prims::Triangles { tris, ids, last: false } });
    }
    if out.len() > first
        && let Some(b) = out.last_mut()
    {
        b.mark_last();
    }
    out.len() - first
}

/// Block `i` of a leaf's run, read without a bounds check: the walks ask only for the
/// blocks of a leaf reference the collapse wrote, from its first to the one marked last
/// (`Bvh::check` verifies both), so `i` is inside `blocks`.
#[inline(always)]
#[allow(unsafe_code, reason = "an unchecked read of a block inside its leaf's run; see SAFETY")]
fn block(blocks: &[Block], i: usize) -> &Block {
    debug_assert!(i < blocks.len());
    // SAFETY: `i` is a block of a leaf's run (see above), all of which lie in `blocks`.
    unsafe { blocks.get_unchecked(i) }
}

/// What a walk does at a leaf: the leaf visitor shared by every wide walk. `leaf` tests
/// the blocks from `first` to the end of their leaf and returns true to stop the walk.
/// `t_max` may fall only in a closest-hit (ordered) walk's visitor: the unordered walks
/// read it once per ray.
pub(crate) trait Leaves<C: Counter> {
    fn leaf(&mut self, blocks: &[Block], first: usize, q: &LeafRay, c: &mut C) -> bool;
    fn t_max(&self) -> f32;
}

/// Finds the closest hit.
pub(crate) struct Closest {
    pub best: Option<Hit>,
    pub t_max: f32,
}

impl<C: Counter> Leaves<C> for Closest {
    #[inline(always)]
    fn leaf(&mut self, blocks: &[Block], first: usize, q: &LeafRay, c: &mut C) -> bool {
        let mut i = first;
        let (best, t_max) = (&mut self.best, &mut self.t_max);
        loop {
            let b = block(blocks, i);
            b.hits(q, *t_max, c, |h| {
                if closer(&h, best) {
                    *t_max = h.t;
                    *best = Some(h);
                }
                false
            });
            if b.is_last() {
                return false;
            }
            i += 1;
        }
    }
    #[inline(always)]
    fn t_max(&self) -> f32 {
        self.t_max
    }
}

/// Stops at the first hit.
pub(crate) struct Any {
    pub t_max: f32,
    pub found: bool,
}

impl<C: Counter> Leaves<C> for Any {
    #[inline(always)]
    fn leaf(&mut self, blocks: &[Block], first: usize, q: &LeafRay, c: &mut C) -> bool {
        // A plain loop over `hits` (inlined), not `each_block` with a closure: the closure
        // was compiled as a function of its own, for the baseline instruction set, so the
        // AVX2 walk called an SSE2 leaf test for every block.
        let mut i = first;
        loop {
            let b = block(blocks, i);
            if b.hits(q, self.t_max, c, |_| true) {
                self.found = true;
                return true;
            }
            if b.is_last() {
                return false;
            }
            i += 1;
        }
    }
    #[inline(always)]
    fn t_max(&self) -> f32 {
        self.t_max
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Calls `f` on each block of the leaf that starts at `first` until it returns true;
    /// returns whether it did. (A plain loop: a `take_while` over the slice was not inlined
    /// into the walks.)
    fn each_block(blocks: &[Block], first: usize, mut f: impl FnMut(&Block) -> bool) -> bool {
        let mut i = first;
        loop {
            let b = &blocks[i];
            if f(b) {
                return true;
            }
            if b.is_last() {
                return false;
            }
            i += 1;
        }
    }

    #[test]
    fn a_leaf_is_cut_into_blocks_and_its_last_is_marked() {
        let tri = |k: u32| PackedPrim::Triangle([Vec3::ZERO, Vec3::X, Vec3::Y * (1 + k) as f32], k);
        let mut prims: Vec<PackedPrim> = (0..6).map(tri).collect();
        prims.insert(2, PackedPrim::Sphere(Sphere::new(Vec3::ONE, 0.5), 9));
        let mut out = Vec::new();
        assert_eq!(push_leaf(&prims[..1], &mut out), 1);
        assert_eq!(push_leaf(&prims, &mut out), 3);
        let lasts: Vec<bool> = out.iter().map(Block::is_last).collect();
        assert_eq!(lasts, [true, false, false, true]);
        let ids: Vec<u32> = out[1..].iter().flat_map(|b| b.ids().collect::<Vec<_>>()).collect();
        assert_eq!(ids, [0, 1, 2, 3, 4, 5, 9]);
        let count = |first| {
            let mut n = 0;
            each_block(&out, first, |_| {
                n += 1;
                false
            });
            n
        };
        assert_eq!((count(0), count(1)), (1, 3));
    }

    #[test]
    fn a_triangle_leaf_read_from_the_set_is_packed_as_from_packed_primitives() {
        let mut set = PrimitiveSet::new(TriangleTest::Watertight);
        let positions: Vec<Vec3> =
            (0..30).map(|i| Vec3::new(i as f32, (i * i % 7) as f32, -0.5 * i as f32)).collect();
        let indices: Vec<[u32; 3]> = (0..10).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
        set.add_mesh(&positions, &indices).unwrap();
        // The leaf order is not the id order.
        let refs: Vec<BuildPrim> =
            [7u32, 2, 9, 0, 4, 1, 8, 3, 6].iter().map(|&id| BuildPrim::new(&set.bounds(id), id)).collect();
        for count in 1..=refs.len() {
            let (mut fast, mut slow) = (vec![], vec![]);
            let n = push_triangles(&refs[..count], &set, &mut fast);
            let m = push_leaf_from(refs[..count].iter().map(|r| PackedPrim::new(&set, r.id())), &mut slow);
            assert_eq!((n, m), (count.div_ceil(4), count.div_ceil(4)));
            assert!(fast == slow, "{count} triangles");
        }
    }
}
