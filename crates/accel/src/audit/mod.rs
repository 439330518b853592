//! Checks of a mesh as the structures see it: its topology (open and non-manifold edges,
//! degenerate triangles) in `topology.rs`, and rays aimed at its shared edges and vertices
//! that must not slip through in `leaks.rs`.

mod leaks;
mod topology;

pub use leaks::{LeakOrigin, LeakProbe, LeakRay, LeakTarget};
pub use topology::{MeshTopology, weld};

/// SplitMix64 (Steele, Lea & Flood 2014, "Fast Splittable Pseudorandom Number
/// Generators", OOPSLA): one seeded stream per probe ray, so the rays do not depend on
/// the thread count.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SplitMix(pub(crate) u64);

impl SplitMix {
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub(crate) fn f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// A uniform point in the unit ball (rejection sampling).
    pub(crate) fn in_ball(&mut self) -> whitted_geom::Vec3 {
        loop {
            let v = whitted_geom::Vec3::new(self.f32(), self.f32(), self.f32()) * 2.0 - 1.0;
            if v.length_squared() <= 1.0 {
                return v;
            }
        }
    }
}
