//! What each structure provides, and the one implementation of [`Accel`] over it: the
//! plain queries pass the zero-sized [`NoCounter`] to the structure's generic walks (so
//! counting compiles away), the counted ones pass the caller's counters.

use crate::{
    Accel, AccelKind, AccelStats, Counter, Hit, NoCounter, PrimitiveSet, TraversalCounters, ValidationError,
};
use whitted_geom::Ray;

/// An acceleration structure's parts and generic walks. Public only inside the crate (its
/// module is private), so the blanket [`Accel`] implementation below is the only one.
pub trait Structure: Send + Sync {
    /// Which structure this is.
    const KIND: AccelKind;
    /// The primitives it was built over.
    fn source(&self) -> &PrimitiveSet;
    /// Its build statistics.
    fn build_stats(&self) -> &AccelStats;
    /// The closest hit, counting the work into `c`.
    fn closest_walk<C: Counter>(&self, ray: &Ray, c: &mut C) -> Option<Hit>;
    /// Whether anything is hit, counting the work into `c`.
    fn any_walk<C: Counter>(&self, ray: &Ray, c: &mut C) -> bool;
    /// The closest hit of each ray of `rays` into `out` (as long), counting into `c`; a
    /// structure whose walks gain from several rays in flight overrides it.
    fn closest_batch<C: Counter>(&self, rays: &[Ray], out: &mut [Option<Hit>], c: &mut C) {
        for (r, o) in rays.iter().zip(out) {
            *o = self.closest_walk(r, c);
        }
    }
    /// Whether each ray of `rays` hits anything, into `out` (as long), counting into `c`.
    fn any_batch<C: Counter>(&self, rays: &[Ray], out: &mut [bool], c: &mut C) {
        for (r, o) in rays.iter().zip(out) {
            *o = self.any_walk(r, c);
        }
    }
    /// Checks every structural invariant.
    fn check_invariants(&self) -> Result<(), ValidationError>;
}

impl<T: Structure> Accel for T {
    fn kind(&self) -> AccelKind {
        T::KIND
    }
    fn primitives(&self) -> &PrimitiveSet {
        self.source()
    }
    fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        self.closest_walk(ray, &mut NoCounter)
    }
    fn occluded(&self, ray: &Ray) -> bool {
        self.any_walk(ray, &mut NoCounter)
    }
    fn closest_hit_counted(&self, ray: &Ray, counters: &mut TraversalCounters) -> Option<Hit> {
        self.closest_walk(ray, counters)
    }
    fn occluded_counted(&self, ray: &Ray, counters: &mut TraversalCounters) -> bool {
        self.any_walk(ray, counters)
    }
    fn closest_hits(&self, rays: &[Ray], out: &mut [Option<Hit>]) {
        assert_eq!(rays.len(), out.len(), "one answer per ray");
        self.closest_batch(rays, out, &mut NoCounter);
    }
    fn occluded_many(&self, rays: &[Ray], out: &mut [bool]) {
        assert_eq!(rays.len(), out.len(), "one answer per ray");
        self.any_batch(rays, out, &mut NoCounter);
    }
    fn stats(&self) -> &AccelStats {
        self.build_stats()
    }
    fn validate(&self) -> Result<(), ValidationError> {
        self.check_invariants()
    }
}
