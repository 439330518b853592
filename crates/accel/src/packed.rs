//! Primitives copied into the order a structure's leaves reference them, so a leaf's
//! primitives sit next to each other in memory and need no index lookups.

use crate::counters::Counter;
use crate::primitive::{Hit, Primitive, PrimitiveSet, RayQuery};
use whitted_geom::{Sphere, Vec3};

/// One primitive by value with its id: 40 bytes for a triangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PackedPrim {
    /// A triangle's vertices and id.
    Triangle([Vec3; 3], u32),
    /// A sphere and its id.
    Sphere(Sphere, u32),
}

impl PackedPrim {
    /// Primitive `id` of `prims`, by value.
    #[must_use]
    pub fn new(prims: &PrimitiveSet, id: u32) -> Self {
        match prims.primitive(id) {
            Primitive::Triangle(p) => Self::Triangle(p, id),
            Primitive::Sphere(s) => Self::Sphere(s, id),
        }
    }

    /// The primitive's id.
    #[inline]
    #[must_use]
    pub fn id(&self) -> u32 {
        match *self {
            Self::Triangle(_, id) | Self::Sphere(_, id) => id,
        }
    }

    /// Intersects the primitive with a prepared ray over [t_min, t_max].
    #[inline(always)]
    #[must_use]
    pub fn intersect(&self, q: &RayQuery, t_max: f32) -> Option<Hit> {
        match *self {
            Self::Triangle([p0, p1, p2], prim) => {
                q.triangle(p0, p1, p2, t_max).map(|(t, u, v)| Hit { t, u, v, prim })
            }
            Self::Sphere(s, prim) => q.sphere(&s, t_max).map(|t| Hit { t, u: 0.0, v: 0.0, prim }),
        }
    }
}

/// Whether `h` should replace `best` as the closest hit: strictly closer, or equally close
/// with a lower id. With this one rule every structure keeps the same hit on a tie, so
/// images do not depend on the structure.
#[inline(always)]
#[must_use]
pub fn closer(h: &Hit, best: &Option<Hit>) -> bool {
    match best {
        None => true,
        Some(b) => h.t < b.t || (h.t == b.t && h.prim < b.prim),
    }
}

/// Tests `prims` for the closest hit, updating `best` and shrinking `t_max`.
#[inline(always)]
pub fn closest_in<'a, C: Counter>(
    prims: impl IntoIterator<Item = &'a PackedPrim>,
    q: &RayQuery,
    t_max: &mut f32,
    best: &mut Option<Hit>,
    c: &mut C,
) {
    for p in prims {
        c.primitive();
        if let Some(h) = p.intersect(q, *t_max)
            && closer(&h, best)
        {
            *t_max = h.t;
            *best = Some(h);
        }
    }
}

/// Whether any of `prims` is hit within [t_min, t_max].
#[inline(always)]
pub fn any_in<'a, C: Counter>(
    prims: impl IntoIterator<Item = &'a PackedPrim>,
    q: &RayQuery,
    t_max: f32,
    c: &mut C,
) -> bool {
    prims.into_iter().any(|p| {
        c.primitive();
        p.intersect(q, t_max).is_some()
    })
}
