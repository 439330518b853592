//! Choosing a wide node's children from the binary SAH tree: start from a binary interior
//! node's two children and keep opening the interior child of largest surface area until
//! the node is full (Wald, Benthin & Boulos 2008, "Getting Rid of Packets", §3; the
//! collapse Embree and tinybvh use for their 4- and 8-wide trees).

use super::node::BvhNode;

/// The binary children of interior node `i`.
pub(super) fn children(nodes: &[BvhNode], i: usize) -> [usize; 2] {
    [i + 1, nodes[i].offset() as usize]
}

/// The up to `width` (at most 8) binary nodes that become the children of the wide node
/// made from binary interior node `i`, in a fixed array with their count.
pub(super) fn wide_children(nodes: &[BvhNode], i: usize, width: usize) -> ([usize; 8], usize) {
    let width = width.min(8);
    let mut slots = [0usize; 8];
    [slots[0], slots[1]] = children(nodes, i);
    let mut n = 2;
    while n < width {
        let mut open = None;
        let mut largest = f32::NEG_INFINITY;
        for (k, &c) in slots[..n].iter().enumerate() {
            let area = nodes[c].bounds.surface_area();
            if !nodes[c].is_leaf() && (open.is_none() || area >= largest) {
                (open, largest) = (Some(k), area);
            }
        }
        let Some(k) = open else { break };
        // The opened node's two children take its place, in order (on a tie in area the
        // last is opened, as `max_by` would).
        let [l, r] = children(nodes, slots[k]);
        slots.copy_within(k + 1..n, k + 2);
        (slots[k], slots[k + 1]) = (l, r);
        n += 1;
    }
    (slots, n)
}
