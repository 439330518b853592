//! The brute-force oracle: every primitive, every ray.

use crate::AccelKind;
use crate::counters::Counter;
use crate::primitive::{Hit, PrimitiveSet, RayQuery};
use crate::stats::AccelStats;
use crate::validate::ValidationError;
use std::sync::Arc;
use std::time::Instant;
use whitted_geom::Ray;

/// Tests every finite primitive against every ray. Slow, obviously right, and kept
/// forever as the reference the other structures are checked against.
#[derive(Debug)]
pub struct BruteForce {
    source: Arc<PrimitiveSet>,
    /// The ids of the finite primitives, in id order.
    ids: Vec<u32>,
    stats: AccelStats,
}

impl BruteForce {
    /// Collects the finite primitives of `prims`.
    #[must_use]
    pub fn new(prims: Arc<PrimitiveSet>) -> Self {
        let start = Instant::now();
        let ids: Vec<u32> = (0..prims.len() as u32).filter(|&i| prims.is_finite(i)).collect();
        let stats = AccelStats {
            build_time: start.elapsed(),
            primitives: prims.len(),
            dropped_primitives: prims.len() - ids.len(),
            nodes: 1,
            leaves: 1,
            depth: 0,
            primitive_references: ids.len(),
            max_leaf_primitives: ids.len(),
            memory_bytes: ids.len() * std::mem::size_of::<u32>(),
            // One leaf that every ray enters: the cost is the primitive count (t_isect = 1).
            sah_cost: ids.len() as f64,
        };
        Self { source: prims, ids, stats }
    }

    fn closest<C: Counter>(&self, ray: &Ray, c: &mut C) -> Option<Hit> {
        if !ray.is_valid() {
            return None;
        }
        let q = RayQuery::new(ray, self.source.triangle_test());
        c.node();
        let mut best: Option<Hit> = None;
        let mut t_max = ray.t_max;
        for &id in &self.ids {
            c.primitive();
            if let Some(h) = self.source.intersect(id, &q, t_max) {
                // Strictly closer only: among equal t the lowest id wins.
                if best.is_none_or(|b| h.t < b.t) {
                    t_max = h.t;
                    best = Some(h);
                }
            }
        }
        best
    }

    fn any<C: Counter>(&self, ray: &Ray, c: &mut C) -> bool {
        if !ray.is_valid() {
            return false;
        }
        let q = RayQuery::new(ray, self.source.triangle_test());
        c.node();
        self.ids.iter().any(|&id| {
            c.primitive();
            self.source.intersect(id, &q, ray.t_max).is_some()
        })
    }
}

impl crate::structure::Structure for BruteForce {
    const KIND: AccelKind = AccelKind::Brute;
    fn source(&self) -> &crate::PrimitiveSet {
        &self.source
    }
    fn build_stats(&self) -> &crate::AccelStats {
        &self.stats
    }
    fn closest_walk<C: crate::Counter>(&self, ray: &whitted_geom::Ray, c: &mut C) -> Option<crate::Hit> {
        self.closest(ray, c)
    }
    fn any_walk<C: crate::Counter>(&self, ray: &whitted_geom::Ray, c: &mut C) -> bool {
        self.any(ray, c)
    }
    fn check_invariants(&self) -> Result<(), crate::ValidationError> {
        self.check()
    }
}

impl BruteForce {
    /// Checks every structural invariant (see [`Accel::validate`]).
    fn check(&self) -> Result<(), ValidationError> {
        let mut expected = (0..self.source.len() as u32).filter(|&i| self.source.is_finite(i));
        for &id in &self.ids {
            if id as usize >= self.source.len() {
                return Err(ValidationError::OutOfRange { prim: id, len: self.source.len() });
            }
            match expected.next() {
                Some(e) if e == id => {}
                Some(e) => return Err(ValidationError::Unreferenced(e)),
                None => return Err(ValidationError::Structure(format!("primitive {id} listed twice"))),
            }
        }
        match expected.next() {
            Some(e) => Err(ValidationError::Unreferenced(e)),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Accel, TraversalCounters};
    use whitted_geom::{Sphere, Vec3};

    fn scene() -> Arc<PrimitiveSet> {
        let mut p = PrimitiveSet::default();
        p.add_mesh(
            &[Vec3::new(-1.0, -1.0, 2.0), Vec3::new(1.0, -1.0, 2.0), Vec3::new(0.0, 1.0, 2.0), Vec3::NAN],
            &[[0, 1, 2], [0, 1, 3]],
        )
        .unwrap();
        p.add_sphere(Sphere::new(Vec3::new(0.0, 0.0, 5.0), 1.0)).unwrap();
        p.add_sphere(Sphere::new(Vec3::new(0.0, 0.0, 8.0), f32::NAN)).unwrap();
        Arc::new(p)
    }

    #[test]
    fn closest_hit_is_the_nearest_primitive() {
        let b = BruteForce::new(scene());
        b.validate().unwrap();
        assert_eq!(b.stats().dropped_primitives, 2);
        let r = Ray::new(Vec3::ZERO, Vec3::Z);
        let h = b.closest_hit(&r).unwrap();
        assert_eq!((h.prim, h.t), (0, 2.0));
        // Past the triangle, the sphere (id 2: after both triangles).
        let r = Ray::with_interval(Vec3::ZERO, Vec3::Z, 2.5, f32::INFINITY);
        assert_eq!(b.closest_hit(&r).unwrap().prim, 2);
        let r = Ray::new(Vec3::new(3.0, 0.0, 0.0), Vec3::Z);
        assert!(b.closest_hit(&r).is_none() && !b.occluded(&r));
    }

    #[test]
    fn occlusion_respects_t_max() {
        let b = BruteForce::new(scene());
        assert!(b.occluded(&Ray::with_interval(Vec3::ZERO, Vec3::Z, 0.0, 2.5)));
        assert!(!b.occluded(&Ray::with_interval(Vec3::ZERO, Vec3::Z, 0.0, 1.5)));
        assert!(!b.occluded(&Ray::new(Vec3::NAN, Vec3::Z)));
    }

    #[test]
    fn counters_see_every_primitive() {
        let b = BruteForce::new(scene());
        let mut c = TraversalCounters::default();
        let _ = b.closest_hit_counted(&Ray::new(Vec3::ZERO, Vec3::Z), &mut c);
        assert_eq!(c, TraversalCounters { nodes: 1, primitives: 2 });
    }

    #[test]
    fn bad_indices_are_refused() {
        let mut p = PrimitiveSet::default();
        let e = p.add_mesh(&[Vec3::ZERO], &[[0, 0, 1]]).unwrap_err();
        assert_eq!(e, crate::PrimitiveError::IndexOutOfRange { triangle: 0, index: 1, vertices: 1 });
        assert!(p.is_empty());
    }
}
