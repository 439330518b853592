//! Checks of a mesh as the structures see it: its topology (open and non-manifold edges,
//! degenerate triangles) in `topology.rs`, and rays aimed at its shared edges and vertices
//! that must not slip through in `leaks.rs`.

mod leaks;
mod topology;

pub use leaks::{LeakOrigin, LeakProbe, LeakRay, LeakTarget};
pub use topology::{MeshTopology, weld};

/// SplitMix64 (Steele, Lea & Flood 2014, "Fast Splittable Pseudorandom Number
/// Generators", OOPSLA): one seeded stream per probe ray, so the rays do not depend on
/// the thread count. The state is the seed.
#[derive(Clone, Copy, Debug)]
pub struct SplitMix(pub u64);

impl SplitMix {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in [0, 1), with 53 bits.
    pub fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.f32()
    }

    /// Uniform in 0..n (n > 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    /// Each coordinate uniform in [lo, hi).
    pub fn vec3(&mut self, lo: f32, hi: f32) -> whitted_geom::Vec3 {
        whitted_geom::Vec3::new(self.range(lo, hi), self.range(lo, hi), self.range(lo, hi))
    }

    /// A uniform unit vector (rejection sampling in the ball, away from its centre).
    pub fn direction(&mut self) -> whitted_geom::Vec3 {
        loop {
            let v = self.vec3(-1.0, 1.0);
            let l = v.length_squared();
            if l > 1e-4 && l <= 1.0 {
                return v / l.sqrt();
            }
        }
    }

    /// A uniform point in the unit ball (rejection sampling).
    pub fn in_ball(&mut self) -> whitted_geom::Vec3 {
        loop {
            let v = whitted_geom::Vec3::new(self.f32(), self.f32(), self.f32()) * 2.0 - 1.0;
            if v.length_squared() <= 1.0 {
                return v;
            }
        }
    }
}
