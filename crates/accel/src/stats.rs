//! What a build produced.

use std::time::Duration;

/// Build and size statistics of an acceleration structure.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AccelStats {
    /// Wall-clock build time.
    pub build_time: Duration,
    /// Primitives in the set the structure was built over.
    pub primitives: usize,
    /// Primitives left out because a vertex, centre or radius was not finite.
    pub dropped_primitives: usize,
    /// Interior nodes plus leaves (or cells, for a grid).
    pub nodes: usize,
    /// Leaves (or non-empty cells).
    pub leaves: usize,
    /// The depth of the deepest leaf (the root has depth 0).
    pub depth: usize,
    /// Primitive references held by the leaves.
    pub primitive_references: usize,
    /// The largest number of primitives in one leaf.
    pub max_leaf_primitives: usize,
    /// Bytes held by the structure itself (not the primitive set).
    pub memory_bytes: usize,
    /// The expected cost of a random ray under the surface area heuristic.
    pub sah_cost: f64,
}

impl AccelStats {
    /// Bytes the structure holds per primitive of the set it was built over.
    #[must_use]
    pub fn bytes_per_primitive(&self) -> f64 {
        if self.primitives == 0 { 0.0 } else { self.memory_bytes as f64 / self.primitives as f64 }
    }

    /// The mean number of primitives per leaf.
    #[must_use]
    pub fn mean_leaf_primitives(&self) -> f64 {
        if self.leaves == 0 { 0.0 } else { self.primitive_references as f64 / self.leaves as f64 }
    }
}
