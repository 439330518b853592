//! Structural invariants that a build must establish.

/// A broken invariant found by [`crate::Accel::validate`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ValidationError {
    /// A primitive that should be reachable is not.
    #[error("primitive {0} is not referenced by any leaf")]
    Unreferenced(u32),
    /// A reference points past the primitive set.
    #[error("reference to primitive {prim}, but the set holds {len}")]
    OutOfRange {
        /// The bad reference.
        prim: u32,
        /// Primitives in the set.
        len: usize,
    },
    /// A node's box does not hold what it should.
    #[error("node {node}: {what}")]
    Bounds {
        /// The node index.
        node: usize,
        /// What is wrong.
        what: String,
    },
    /// A count or size does not hold.
    #[error("{0}")]
    Structure(String),
}
