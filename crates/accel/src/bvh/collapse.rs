//! Choosing a wide node's children from the binary SAH tree: start from a binary interior
//! node's two children and keep opening the interior child of largest surface area until
//! the node is full (Wald, Benthin & Boulos 2008, "Getting Rid of Packets", §3; the
//! collapse Embree and tinybvh use for their 4- and 8-wide trees).

use super::node::BvhNode;

/// The binary children of interior node `i`.
pub(super) fn children(nodes: &[BvhNode], i: usize) -> [usize; 2] {
    [i + 1, nodes[i].offset() as usize]
}

/// The up to `width` binary nodes that become the children of the wide node made from
/// binary interior node `i`.
pub(super) fn wide_children(nodes: &[BvhNode], i: usize, width: usize) -> Vec<usize> {
    let mut slots: Vec<usize> = children(nodes, i).to_vec();
    while slots.len() < width {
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
    slots
}
