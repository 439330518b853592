//! Traversal work counters, compiled out of the normal query path.
//!
//! Traversal code is generic over [`Counter`]; the plain queries pass [`NoCounter`],
//! whose methods are empty and inline away, so counting costs nothing unless asked for.

/// Receives traversal events.
pub trait Counter {
    /// A node or cell was visited.
    fn node(&mut self);
    /// A primitive was tested.
    fn primitive(&mut self);
}

/// Counts nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoCounter;

impl Counter for NoCounter {
    #[inline(always)]
    fn node(&mut self) {}
    #[inline(always)]
    fn primitive(&mut self) {}
}

/// Counts nodes (or grid cells) visited and primitives tested.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TraversalCounters {
    /// Nodes or cells visited.
    pub nodes: u64,
    /// Primitive intersection tests.
    pub primitives: u64,
}

impl TraversalCounters {
    /// nodes + primitives: the cost measure of the heatmaps.
    #[must_use]
    pub fn total(&self) -> u64 {
        self.nodes + self.primitives
    }
}

impl Counter for TraversalCounters {
    #[inline(always)]
    fn node(&mut self) {
        self.nodes += 1;
    }
    #[inline(always)]
    fn primitive(&mut self) {
        self.primitives += 1;
    }
}
