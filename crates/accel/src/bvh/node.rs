//! The BVH node: 32 bytes, two to a 64-byte cache line.

use whitted_geom::Aabb;

/// A node of the flattened BVH, in depth-first order: an interior node's first child is
/// the next node and `offset` is its second child; a leaf's primitives are
/// `offset .. offset + count` of the packed primitive array.
///
/// Layout (32 bytes): the box (24 bytes: min xyz, max xyz), `offset` (4 bytes), and
/// `meta` (4 bytes: the primitive count in the upper 30 bits, 0 for an interior node, and
/// the split axis in the lower 2 bits).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
pub struct BvhNode {
    /// The box around everything below the node.
    pub bounds: Aabb,
    offset: u32,
    meta: u32,
}

const _: () = assert!(std::mem::size_of::<BvhNode>() == 32);

impl BvhNode {
    /// An interior node split on `axis` whose second child is node `second_child`.
    #[must_use]
    pub fn interior(bounds: Aabb, axis: usize, second_child: u32) -> Self {
        Self { bounds, offset: second_child, meta: axis as u32 }
    }

    /// A leaf holding `count` (≥ 1) primitives from `first`.
    #[must_use]
    pub fn leaf(bounds: Aabb, first: u32, count: u32) -> Self {
        debug_assert!((1..(1 << 30)).contains(&count));
        Self { bounds, offset: first, meta: count << 2 }
    }

    /// The node with its child index moved by `base` (a leaf's primitives stay): for a
    /// subtree built on its own and appended at `base`.
    #[must_use]
    pub fn shifted(self, base: u32) -> Self {
        if self.is_leaf() { self } else { Self { offset: self.offset + base, ..self } }
    }

    /// Whether the node is a leaf.
    #[inline(always)]
    #[must_use]
    pub fn is_leaf(&self) -> bool {
        self.meta >> 2 != 0
    }

    /// The number of primitives of a leaf (0 for an interior node).
    #[inline(always)]
    #[must_use]
    pub fn count(&self) -> u32 {
        self.meta >> 2
    }

    /// The split axis of an interior node.
    #[inline(always)]
    #[must_use]
    pub fn axis(&self) -> usize {
        (self.meta & 3) as usize
    }

    /// The second child of an interior node, or the first primitive of a leaf.
    #[inline(always)]
    #[must_use]
    pub fn offset(&self) -> u32 {
        self.offset
    }
}
