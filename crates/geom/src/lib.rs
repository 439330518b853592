//! The geometric kernels of whitted: rays, intervals, axis-aligned boxes, spheres,
//! triangles and the robust spawning of secondary rays.
//!
//! Everything here is `f32` and allocation-free. Each kernel answers one question
//! about the ray r(t) = o + t·d restricted to its interval [t_min, t_max], and each
//! cites the paper it implements. Error bounds follow Higham's γₙ (see [`float`]).
#![deny(missing_docs)]

pub mod aabb;
pub mod float;
pub mod interval;
pub mod offset;
pub mod ray;
pub mod sphere;
pub mod triangle;
pub mod triangle4;

pub use aabb::{Aabb, BoxRay};
pub use glam::Vec3;
pub use interval::Interval;
pub use offset::{offset_ray_origin, spawn_ray, spawn_ray_to};
pub use ray::Ray;
pub use sphere::{Sphere, SphereHit};
pub use triangle::{TriangleHit, TriangleTest, WatertightRay};
pub use triangle4::Triangle4;
