//! Leak probes: rays aimed exactly at `f32` points on the shared edges of a mesh and at its
//! vertices, where a test that is not watertight lets rays slip between the triangles
//! (Woop, Benthin & Wald 2013, §1), and where rounding in a structure's traversal decides
//! which cells (and so which triangles) a ray sees.
//!
//! A probe ray starts a little inside the surface (or outside it, or at a given point) and
//! is aimed at a target on the surface, with t = 1 at the target. It leaks when the
//! closest hit is missing or lies well past the target, or when the any-hit query over
//! [0, t_leak] finds nothing: the ray went through the surface there.

use super::SplitMix;
use super::topology::edge_uses;
use crate::Accel;
use rayon::prelude::*;
use whitted_geom::{Ray, Vec3};

/// A point the probes aim at: a vertex, or a point on the edge from `a` to `b`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LeakTarget {
    /// The edge's first vertex (or the vertex).
    pub a: Vec3,
    /// The edge's second vertex (equal to `a` for a vertex).
    pub b: Vec3,
    /// The outward direction there (for the winding of the mesh; unit length): the
    /// area-weighted normal of the triangles around the vertex, or around both ends of
    /// the edge.
    pub normal: Vec3,
    /// How far inside the surface an inside probe starts: half the shortest edge at the
    /// target, but at least 16 ULPs of its largest coordinate.
    pub depth: f32,
}

/// Where the probe rays start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LeakOrigin {
    /// `depth` behind the surface (against the normal, within 73° of it): from inside a
    /// closed mesh. Probes that do not cross every triangle around the target the same
    /// way are left out (`ray` returns `None`), as for `Outside`.
    Inside,
    /// In front of the surface, at distances from `depth` up to 10⁴·`depth`.
    Outside,
    /// Within `radius` of a point (the centre of a convex closed mesh, say); probes more
    /// than 73° from the target's normal are left out (`ray` returns `None`).
    Point(Vec3, f32),
}

/// One probe: the ray (t = 1 at the target) and the t past which a hit means a leak.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LeakRay {
    /// The ray.
    pub ray: Ray,
    /// A hit after this t is on some other surface: the ray went through the target.
    pub t_leak: f32,
}

/// The probes of one mesh from one kind of origin.
#[derive(Clone, Debug)]
pub struct LeakProbe {
    targets: Vec<LeakTarget>,
    /// Per target, the range of `fan` holding the triangles around it.
    fans: Vec<(u32, u32)>,
    fan: Vec<u32>,
    /// Each triangle's unit normal (zero for one of zero area).
    face_normals: Vec<Vec3>,
    edges: usize,
    origin: LeakOrigin,
    seed: u64,
}

impl LeakProbe {
    /// Targets on every edge shared by exactly two triangles and at every vertex whose
    /// edges are all shared, of the welded mesh `(positions, triangles)`.
    #[must_use]
    pub fn new(positions: &[Vec3], triangles: &[[u32; 3]], origin: LeakOrigin, seed: u64) -> Self {
        let uses = edge_uses(triangles);
        // Area-weighted vertex normals (the unnormalised face normals summed), so that the
        // slivers and folds that rounding makes far from the origin barely count.
        let mut vertex_normal = vec![glam::DVec3::ZERO; positions.len()];
        let mut vertex_open = vec![false; positions.len()];
        let mut shortest = vec![f32::INFINITY; positions.len()];
        let mut vertex_faces: Vec<Vec<u32>> = vec![Vec::new(); positions.len()];
        let mut edge_faces: std::collections::HashMap<(u32, u32), Vec<u32>> =
            std::collections::HashMap::with_capacity(uses.len());
        let mut face_normals = Vec::with_capacity(triangles.len());
        for (k, &[a, b, c]) in triangles.iter().enumerate() {
            let [pa, pb, pc] = [a, b, c].map(|i| positions[i as usize].as_dvec3());
            let n = (pb - pa).cross(pc - pa);
            face_normals.push(n.normalize_or_zero().as_vec3());
            for (p, q) in [(a, b), (b, c), (c, a)] {
                if p == q {
                    continue;
                }
                edge_faces.entry((p.min(q), p.max(q))).or_default().push(k as u32);
                let len = positions[p as usize].distance(positions[q as usize]);
                for v in [p, q] {
                    vertex_open[v as usize] |= uses[&(p.min(q), p.max(q))] != 2;
                    shortest[v as usize] = shortest[v as usize].min(len);
                }
            }
            for v in [a, b, c] {
                vertex_normal[v as usize] += n;
                vertex_faces[v as usize].push(k as u32);
            }
        }
        let unit = |n: glam::DVec3| n.try_normalize().map(|n| n.as_vec3());
        let depth = |p: Vec3, len: f32| (0.5 * len).max(16.0 * ulp(p.abs().max_element()));
        let mut keys: Vec<(u32, u32)> = uses.iter().filter(|&(_, &n)| n == 2).map(|(&k, _)| k).collect();
        keys.sort_unstable();
        let mut targets = Vec::with_capacity(keys.len() + positions.len());
        let (mut fans, mut fan) = (Vec::new(), Vec::new());
        let mut add_fan = |faces: &[u32]| {
            fans.push((fan.len() as u32, (fan.len() + faces.len()) as u32));
            fan.extend_from_slice(faces);
        };
        for (p, q) in keys {
            let (a, b) = (positions[p as usize], positions[q as usize]);
            if let Some(normal) = unit(vertex_normal[p as usize] + vertex_normal[q as usize]) {
                let d = depth(a, shortest[p as usize].min(shortest[q as usize]));
                targets.push(LeakTarget { a, b, normal, depth: d });
                add_fan(&edge_faces[&(p, q)]);
            }
        }
        let edges = targets.len();
        for (i, &a) in positions.iter().enumerate() {
            if let (false, Some(normal)) = (vertex_open[i], unit(vertex_normal[i]))
                && shortest[i].is_finite()
            {
                targets.push(LeakTarget { a, b: a, normal, depth: depth(a, shortest[i]) });
                add_fan(&vertex_faces[i]);
            }
        }
        Self { targets, fans, fan, face_normals, edges, origin, seed }
    }

    /// The targets: the edges first, then the vertices.
    #[must_use]
    pub fn targets(&self) -> &[LeakTarget] {
        &self.targets
    }

    /// How many targets are points on edges (the rest are vertices).
    #[must_use]
    pub fn edge_targets(&self) -> usize {
        self.edges
    }

    /// Probe `i`: target `i mod targets`, at the edge's midpoint on the first round and at a
    /// random `f32` point on it after; from its own seeded stream.
    #[must_use]
    pub fn ray(&self, i: u64) -> Option<LeakRay> {
        let n = self.targets.len() as u64;
        if n == 0 {
            return None;
        }
        let t = &self.targets[(i % n) as usize];
        let mut rng = SplitMix(self.seed ^ i.wrapping_mul(0xD1B5_4A32_D192_ED03));
        let s = if i < n { 0.5 } else { rng.f32() };
        let target = t.a + s * (t.b - t.a);
        // Within 73° of the normal: (n + 0.7·ball) · n ≥ 0.3.
        let m = (t.normal + 0.7 * rng.in_ball()).normalize_or(t.normal);
        let origin = match self.origin {
            LeakOrigin::Inside => target - t.depth * m,
            LeakOrigin::Outside => target + t.depth * 10f32.powf(4.0 * rng.f32()) * m,
            LeakOrigin::Point(c, r) => c + r * rng.in_ball(),
        };
        let dir = target - origin;
        let dist = dir.length();
        if dist.is_nan() || dist <= 0.0 || !dir.is_finite() {
            return None;
        }
        let crosses = match self.origin {
            // Not grazing: the ray, aimed to within rounding, could pass the silhouette.
            LeakOrigin::Point(..) => (dir.dot(t.normal) / dist).abs() >= 0.3,
            _ => self.crosses(i % n, dir / dist),
        };
        if !crosses {
            return None;
        }
        // Half the depth past the target, and at least 16 ULPs of t: a hit's t is rounded.
        Some(LeakRay { ray: Ray::new(origin, dir), t_leak: 1.0 + 0.5 * t.depth / dist + 16.0 * f32::EPSILON })
    }

    /// Whether a ray along `d` (unit) crosses every triangle around target `k` the same
    /// way and not within 0.06° of its plane: it goes through the surface there rather
    /// than touching a ridge or a crease (where, started on the wrong side of a thin part,
    /// it may miss legitimately). Triangles of zero area are left out.
    fn crosses(&self, k: u64, d: Vec3) -> bool {
        let (lo, hi) = self.fans[k as usize];
        let mut sign = 0.0f32;
        for &f in &self.fan[lo as usize..hi as usize] {
            let n = self.face_normals[f as usize];
            if n == Vec3::ZERO {
                continue;
            }
            let c = d.dot(n);
            if c.abs() < 1e-3 || c * sign < 0.0 {
                return false;
            }
            sign = c;
        }
        sign != 0.0
    }

    /// Whether `probe` leaks through `accel`: the closest hit is missing or past
    /// `t_leak`, or nothing occludes [0, t_leak].
    #[must_use]
    pub fn leaks(accel: &dyn Accel, probe: &LeakRay) -> bool {
        let closest = accel.closest_hit(&probe.ray).is_none_or(|h| h.t > probe.t_leak);
        let mut short = probe.ray;
        short.t_max = probe.t_leak;
        closest || !accel.occluded(&short)
    }

    /// Of probes `range`, how many are rays (see [`LeakProbe::ray`]) and how many of those
    /// leak through `accel` (in parallel).
    #[must_use]
    pub fn count_leaks(&self, accel: &dyn Accel, range: std::ops::Range<u64>) -> (u64, u64) {
        range
            .into_par_iter()
            .filter_map(|i| self.ray(i))
            .map(|p| (1, u64::from(Self::leaks(accel, &p))))
            .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1))
    }
}

/// The spacing of `f32` values at magnitude `x`.
fn ulp(x: f32) -> f32 {
    let x = x.abs().max(f32::MIN_POSITIVE);
    x.next_up() - x
}
