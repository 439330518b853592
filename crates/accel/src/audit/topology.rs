//! The topology of a triangle mesh: vertices welded by position, then every edge counted
//! by the triangles that use it. An edge of one triangle is open (a boundary), of two is
//! shared, of more is non-manifold; a mesh with only shared edges is closed.

use std::collections::HashMap;
use whitted_geom::Vec3;
use whitted_geom::triangle::is_degenerate;

/// Welds vertices at bit-identical positions (−0 and +0 alike): returns the distinct
/// positions and the triangles re-indexed into them. Triangles naming a vertex past
/// `positions` are left out.
#[must_use]
pub fn weld(positions: &[Vec3], triangles: &[[u32; 3]]) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let key = |p: Vec3| [p.x + 0.0, p.y + 0.0, p.z + 0.0].map(f32::to_bits);
    let mut index: HashMap<[u32; 3], u32> = HashMap::new();
    let mut welded = Vec::new();
    let remap: Vec<u32> = positions
        .iter()
        .map(|&p| {
            *index.entry(key(p)).or_insert_with(|| {
                welded.push(p);
                welded.len() as u32 - 1
            })
        })
        .collect();
    let tris = triangles
        .iter()
        .filter(|t| t.iter().all(|&i| (i as usize) < remap.len()))
        .map(|t| t.map(|i| remap[i as usize]))
        .collect();
    (welded, tris)
}

/// Edge and triangle counts of a welded mesh.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct MeshTopology {
    /// Triangles.
    pub triangles: usize,
    /// Distinct vertex positions.
    pub vertices: usize,
    /// Distinct edges.
    pub edges: usize,
    /// Edges of exactly one triangle.
    pub boundary_edges: usize,
    /// Edges of three or more triangles.
    pub non_manifold_edges: usize,
    /// Triangles of zero area in exact arithmetic: two vertices coincide or all three are
    /// collinear (the cross product of the edges, exact in `f64` for these inputs, is 0).
    pub degenerate: usize,
    /// Triangles of non-zero exact area whose cross product rounds to zero in `f32`: the
    /// kernels' [`is_degenerate`] calls them degenerate.
    pub degenerate_in_f32: usize,
}

impl MeshTopology {
    /// Counts the edges of the welded mesh `(positions, triangles)` (see [`weld`]).
    #[must_use]
    pub fn new(positions: &[Vec3], triangles: &[[u32; 3]]) -> Self {
        let uses = edge_uses(triangles);
        let mut t = Self { triangles: triangles.len(), vertices: positions.len(), ..Self::default() };
        t.edges = uses.len();
        t.boundary_edges = uses.values().filter(|&&n| n == 1).count();
        t.non_manifold_edges = uses.values().filter(|&&n| n > 2).count();
        for tri in triangles {
            let [a, b, c] = tri.map(|i| positions[i as usize]);
            if exactly_degenerate(a, b, c) {
                t.degenerate += 1;
            } else if is_degenerate(a, b, c) {
                t.degenerate_in_f32 += 1;
            }
        }
        t
    }

    /// Whether every edge is shared by exactly two triangles.
    #[must_use]
    pub fn is_closed(&self) -> bool {
        self.triangles > 0 && self.boundary_edges == 0 && self.non_manifold_edges == 0
    }
}

/// How many triangles use each edge (vertex pair, lower index first). Repeated vertices
/// within a triangle make no edge.
pub(crate) fn edge_uses(triangles: &[[u32; 3]]) -> HashMap<(u32, u32), u32> {
    let mut uses: HashMap<(u32, u32), u32> = HashMap::with_capacity(triangles.len() * 3 / 2);
    for &[a, b, c] in triangles {
        for (p, q) in [(a, b), (b, c), (c, a)] {
            if p != q {
                *uses.entry((p.min(q), p.max(q))).or_insert(0) += 1;
            }
        }
    }
    uses
}

/// Zero area in exact arithmetic: the edge vectors' cross product in `f64`, where the
/// differences of `f32` coordinates within 2²⁹ of each other and their products are exact.
fn exactly_degenerate(a: Vec3, b: Vec3, c: Vec3) -> bool {
    let (a, b, c) = (a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
    (b - a).cross(c - a) == glam::DVec3::ZERO
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit cube of 12 triangles, every vertex repeated per face (as an OBJ without
    /// shared indices would give it).
    fn cube_soup() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let corners = |i: u32| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32);
        let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
        let (mut v, mut f) = (Vec::new(), Vec::new());
        for q in quads {
            let base = v.len() as u32;
            v.extend(q.iter().map(|&i| corners(i)));
            f.push([base, base + 1, base + 2]);
            f.push([base, base + 2, base + 3]);
        }
        (v, f)
    }

    #[test]
    fn a_welded_cube_is_closed_and_a_holed_one_is_not() {
        let (v, f) = cube_soup();
        assert_eq!(MeshTopology::new(&v, &f).boundary_edges, 24, "unwelded: every face edge is open");
        let (v, f) = weld(&v, &f);
        let t = MeshTopology::new(&v, &f);
        assert_eq!((t.vertices, t.edges, t.boundary_edges, t.non_manifold_edges), (8, 18, 0, 0));
        assert!(t.is_closed());
        let t = MeshTopology::new(&v, &f[1..]);
        assert_eq!(t.boundary_edges, 3);
        assert!(!t.is_closed());
    }

    #[test]
    fn non_manifold_and_degenerate_triangles_are_counted() {
        let v = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z, -Vec3::Y, 2.0 * Vec3::X];
        let f = vec![[0, 1, 2], [0, 1, 3], [0, 1, 4], [0, 1, 5]];
        let t = MeshTopology::new(&v, &f);
        assert_eq!((t.non_manifold_edges, t.degenerate), (1, 1));
        // A tiny triangle whose cross product underflows in f32 only.
        let v = vec![Vec3::splat(1e-25), Vec3::new(2e-25, 1e-25, 1e-25), Vec3::new(1e-25, 2e-25, 1e-25)];
        let t = MeshTopology::new(&v, &[[0, 1, 2]]);
        assert_eq!((t.degenerate, t.degenerate_in_f32), (0, 1));
    }
}
