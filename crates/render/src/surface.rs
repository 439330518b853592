//! The surface data of a hit, and how it is computed on a set of meshes whose triangles
//! were added to one primitive set in order (the world's meshes, or an instanced
//! object's).

use crate::material::MaterialId;
use crate::mesh::Mesh;
use glam::{Vec2, Vec3};
use whitted_accel::{Hit, PrimitiveSet};
use whitted_geom::Ray;
use whitted_geom::triangle::barycentric_point;

/// The surface data of the hit the integrator keeps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceInteraction {
    /// The hit point, on the surface (from barycentrics or re-projected onto the sphere).
    pub p: Vec3,
    /// The unit geometric normal, on the front side of the surface (for a mesh with vertex
    /// normals, the side the shading normal is on).
    pub ng: Vec3,
    /// The unit shading normal, on the same side as `ng`.
    pub ns: Vec3,
    /// Texture coordinates.
    pub uv: Vec2,
    /// The second set of texture coordinates (`Mesh::uvs1`; `uv` for a mesh without).
    pub uv1: Vec2,
    /// The interpolated vertex colour, multiplying the diffuse texture (1 without).
    pub colour: Vec3,
    /// The material.
    pub material: MaterialId,
    /// The primitive id.
    pub prim: u32,
}

/// Up to this many meshes, the mesh of a triangle is found by counting rather than by
/// binary search ([`MeshSet::mesh_of`]).
const FEW_MESHES: usize = 16;

/// Meshes whose triangles are the first ids of a primitive set, in order.
#[derive(Clone, Debug, Default)]
pub(crate) struct MeshSet {
    pub(crate) meshes: Vec<Mesh>,
    /// The id of each mesh's first triangle.
    pub(crate) first_triangle: Vec<u32>,
    /// With at most [`FEW_MESHES`] meshes, `first_triangle` padded with `u32::MAX` (which
    /// no triangle id reaches: ids count triangles, and there are fewer than 2³² − 1).
    few_first: Option<[u32; FEW_MESHES]>,
    /// Each triangle's unit geometric normal, (p₁ − p₀) × (p₂ − p₀) normalised, in id order
    /// from the first mesh's first triangle; zero for a triangle that rounding collapsed.
    /// Made once with the set: per hit, its square root and division were the longest
    /// wait before the shadow rays' offset origin (perf: the most sampled instruction of
    /// the Cornell box render), for 12 bytes per triangle.
    geometric_normals: Vec<Vec3>,
    /// Per mesh, whether its every triangle has three equal unit vertex normals (a box, a
    /// wall, a faceted export): its shading normal is that normal, without interpolating
    /// three equal vectors and normalising the result (a square root and a division on
    /// the way from the hit to its shading).
    faceted: Vec<bool>,
}

/// Whether every triangle of `mesh` has three bitwise equal vertex normals of unit length
/// (within a few ULPs of 1 in the squared length, what a normalised `f32` vector has).
fn is_faceted(mesh: &Mesh) -> bool {
    !mesh.normals.is_empty()
        && mesh.indices.iter().all(|t| {
            let [n0, n1, n2] = t.map(|i| mesh.normals[i as usize]);
            n0 == n1 && n1 == n2 && (n0.length_squared() - 1.0).abs() <= 4.0 * f32::EPSILON
        })
}

/// The unit geometric normal of triangle (p₀, p₁, p₂), or zero if rounding collapsed it.
#[inline(always)]
fn geometric_normal([p0, p1, p2]: [Vec3; 3]) -> Vec3 {
    (p1 - p0).cross(p2 - p0).try_normalize().unwrap_or(Vec3::ZERO)
}

impl MeshSet {
    /// Adds the triangles of every mesh to `prims`, in order.
    pub(crate) fn new(
        meshes: Vec<Mesh>,
        prims: &mut PrimitiveSet,
    ) -> Result<Self, whitted_accel::PrimitiveError> {
        let mut first_triangle = Vec::with_capacity(meshes.len());
        for mesh in &meshes {
            first_triangle.push(prims.add_mesh(&mesh.positions, &mesh.indices)?.start);
        }
        Ok(Self::with_first_triangles(meshes, first_triangle))
    }

    /// The set of `meshes` whose first triangles have the consecutive ids `first_triangle`
    /// (each mesh's triangles follow the previous mesh's, as `PrimitiveSet::add_mesh` numbers
    /// them).
    fn with_first_triangles(meshes: Vec<Mesh>, first_triangle: Vec<u32>) -> Self {
        let few_first = (first_triangle.len() <= FEW_MESHES).then(|| {
            let mut few = [u32::MAX; FEW_MESHES];
            few[..first_triangle.len()].copy_from_slice(&first_triangle);
            few
        });
        let geometric_normals = meshes
            .iter()
            .flat_map(|mesh| {
                mesh.indices.iter().map(|t| geometric_normal(t.map(|i| mesh.positions[i as usize])))
            })
            .collect();
        let faceted = meshes.iter().map(is_faceted).collect();
        Self { meshes, first_triangle, few_first, geometric_normals, faceted }
    }

    /// The index of the mesh holding triangle `prim` (one of these meshes' triangles): the
    /// last mesh whose first triangle is at or before it. For a few meshes, the count of
    /// first triangles at or before it, over a fixed array: independent comparisons that
    /// the compiler makes a few SIMD ones, where the binary search was a chain of dependent
    /// steps that the hit's point and the shadow rays waited on (about 5 % of the Cornell
    /// box render's time, perf, for its 8 meshes). The same index: `first_triangle` is
    /// sorted, so the count is the partition point.
    #[inline(always)]
    fn mesh_of(&self, prim: u32) -> usize {
        match &self.few_first {
            Some(few) => few.iter().map(|&first| usize::from(first <= prim)).sum::<usize>() - 1,
            None => self.first_triangle.partition_point(|&first| first <= prim) - 1,
        }
    }

    /// The mesh holding triangle `prim` (one of these meshes' triangles), the triangle's
    /// index in it and its three vertex indices.
    #[inline(always)]
    fn triangle(&self, prim: u32) -> (&Mesh, usize, [usize; 3]) {
        let (_, mesh, local, indices) = self.triangle_of(prim);
        (mesh, local, indices)
    }

    /// [`MeshSet::triangle`] with the mesh's index in the set first.
    #[inline(always)]
    fn triangle_of(&self, prim: u32) -> (usize, &Mesh, usize, [usize; 3]) {
        let mesh_index = self.mesh_of(prim);
        let mesh = &self.meshes[mesh_index];
        let local = (prim - self.first_triangle[mesh_index]) as usize;
        (mesh_index, mesh, local, mesh.indices[local].map(|i| i as usize))
    }

    /// The surface data for `hit` of `ray` on triangle `hit.prim` of the primitive set
    /// these meshes were added to ([`MeshSet::new`]), which must be one of their triangles.
    #[inline(always)]
    pub(crate) fn interaction(&self, ray: &Ray, hit: &Hit) -> SurfaceInteraction {
        let (mesh_index, mesh, local, [i0, i1, i2]) = self.triangle_of(hit.prim);
        // The mesh's own copy of the vertices `prims` was built from (the same values,
        // without a second index lookup).
        let [p0, p1, p2] = [i0, i1, i2].map(|i| mesh.positions[i]);
        let (u, v) = (hit.u, hit.v);
        let w = 1.0 - u - v;
        let p = barycentric_point(p0, p1, p2, u, v);
        let mut ng = self.geometric_normals[(hit.prim - self.first_triangle[0]) as usize];
        // A triangle that rounding collapsed has no normal; the watertight test still
        // reports its hits (they close the surface), so face the ray.
        if ng == Vec3::ZERO {
            ng = -ray.dir.normalize_or_zero();
        }
        let ns = if mesh.normals.is_empty() {
            ng
        } else {
            let n = if self.faceted[mesh_index] {
                mesh.normals[i0]
            } else {
                let n = w * mesh.normals[i0] + u * mesh.normals[i1] + v * mesh.normals[i2];
                n.try_normalize().unwrap_or(ng)
            };
            // Vertex normals decide which side is the front (pbrt-v4 §6.5.3).
            if ng.dot(n) < 0.0 {
                ng = -ng;
            }
            n
        };
        let uv = if mesh.uvs.is_empty() {
            Vec2::new(u, v)
        } else {
            w * mesh.uvs[i0] + u * mesh.uvs[i1] + v * mesh.uvs[i2]
        };
        let uv1 =
            if mesh.uvs1.is_empty() { uv } else { w * mesh.uvs1[i0] + u * mesh.uvs1[i1] + v * mesh.uvs1[i2] };
        let colour = if mesh.colours.is_empty() {
            Vec3::ONE
        } else {
            w * mesh.colours[i0] + u * mesh.colours[i1] + v * mesh.colours[i2]
        };
        SurfaceInteraction { p, ng, ns, uv, uv1, colour, material: mesh.material(local), prim: hit.prim }
    }

    /// ∂p/∂u and ∂p/∂v of triangle `prim` (one of these meshes' triangles), for the uv
    /// [`MeshSet::interaction`] reports (the mesh's, or without them the barycentric
    /// (u, v), so vertex 0, 1, 2 at (0, 0), (1, 0), (0, 1)), or for its `uv1` if
    /// `second_set`; `ng` is the hit's geometric normal, for degenerate uv (see
    /// `bump::triangle_derivatives`).
    pub(crate) fn derivatives(&self, prim: u32, ng: Vec3, second_set: bool) -> [Vec3; 2] {
        let (mesh, _, [i0, i1, i2]) = self.triangle(prim);
        let p = [i0, i1, i2].map(|i| mesh.positions[i]);
        let set = mesh.uv_set(second_set);
        let uv = if set.is_empty() { [Vec2::ZERO, Vec2::X, Vec2::Y] } else { [i0, i1, i2].map(|i| set[i]) };
        crate::bump::triangle_derivatives(p, uv, ng)
    }

    /// The mesh's own tangent at barycentrics (`u`, `v`) of triangle `prim` (one of these
    /// meshes' triangles), interpolated, with the sign of its w (the first vertex's: w is
    /// ±1 per vertex, equal over a triangle but for seams); `None` for a mesh without.
    pub(crate) fn tangent(&self, prim: u32, u: f32, v: f32) -> Option<(Vec3, f32)> {
        let (mesh, _, indices) = self.triangle(prim);
        if mesh.tangents.is_empty() {
            return None;
        }
        let [t0, t1, t2] = indices.map(|i| mesh.tangents[i]);
        let t = (1.0 - u - v) * t0.truncate() + u * t1.truncate() + v * t2.truncate();
        Some((t, if t0.w < 0.0 { -1.0 } else { 1.0 }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A vector's bits, for comparisons to the bit.
    fn bits(v: Vec3) -> [u32; 3] {
        v.to_array().map(f32::to_bits)
    }

    #[test]
    fn hits_carry_each_triangles_own_unit_normal_and_a_collapsed_one_faces_the_ray() {
        let mesh = |positions: Vec<Vec3>, indices: Vec<[u32; 3]>| Mesh {
            positions,
            indices,
            materials: vec![MaterialId(0)],
            ..Mesh::default()
        };
        let mut prims = PrimitiveSet::new(whitted_geom::TriangleTest::Watertight);
        let tilted = vec![Vec3::new(0.0, 0.0, 0.0), Vec3::new(3.0, 0.5, 0.1), Vec3::new(0.2, 2.0, 1.5)];
        let a = mesh(tilted.clone(), vec![[0, 1, 2], [0, 2, 1]]);
        // A second mesh: a proper triangle and one whose vertices are on a line.
        let line = vec![Vec3::ZERO, Vec3::X, Vec3::new(2.0, 0.0, 0.0), Vec3::Y];
        let b = mesh(line.clone(), vec![[0, 1, 2], [0, 1, 3]]);
        // A triangle outside the set first, so that the set's ids do not start at 0.
        prims.add_mesh(&tilted, &[[0, 1, 2]]).unwrap();
        let set = MeshSet::new(vec![a, b], &mut prims).unwrap();
        let ray = Ray::new(Vec3::new(0.5, 0.5, 5.0), Vec3::new(0.3, 0.0, -2.0));
        let expect = [
            (tilted[1] - tilted[0]).cross(tilted[2] - tilted[0]).normalize(),
            (tilted[2] - tilted[0]).cross(tilted[1] - tilted[0]).normalize(),
            -ray.dir.normalize(), // the collapsed triangle faces the ray
            Vec3::Z,
        ];
        for (prim, want) in (1u32..).zip(expect) {
            let hit = Hit { t: 1.0, u: 0.25, v: 0.25, prim };
            let si = set.interaction(&ray, &hit);
            assert_eq!(bits(si.ng), bits(want), "triangle {prim}");
        }
    }

    /// A mesh whose every triangle has three equal unit vertex normals shades with that
    /// normal as it is; any other interpolates and normalises (within rounding of the
    /// same normal where the three are equal but not unit).
    #[test]
    fn a_faceted_mesh_shades_with_its_vertex_normal_and_others_interpolate() {
        let positions = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.0)];
        let n = Vec3::new(0.6, 0.0, 0.8); // unit to the bit
        assert_eq!(n.length_squared(), 1.0);
        let tilted = Vec3::new(0.0, 0.6, 0.8);
        let with_normals = |normals: Vec<Vec3>| Mesh {
            positions: positions.clone(),
            normals,
            indices: vec![[0, 1, 2], [1, 3, 2]],
            materials: vec![MaterialId(0)],
            ..Mesh::default()
        };
        let cases = [
            (vec![n; 4], true),
            (vec![n * 2.0; 4], false),                // equal, not unit
            (vec![n, n, n, tilted], false),           // one triangle's normals differ
            (vec![tilted, tilted, tilted, n], false), // the first is faceted, the second not
            (Vec::new(), false),                      // no vertex normals
        ];
        let ray = Ray::new(Vec3::new(0.3, 0.3, 5.0), Vec3::NEG_Z);
        for (normals, faceted) in cases {
            let mesh = with_normals(normals.clone());
            assert_eq!(is_faceted(&mesh), faceted, "{normals:?}");
            let mut prims = PrimitiveSet::new(whitted_geom::TriangleTest::Watertight);
            let set = MeshSet::new(vec![mesh.clone()], &mut prims).unwrap();
            assert_eq!(set.faceted, vec![faceted]);
            for (prim, (u, v)) in [(0, (0.2, 0.3)), (1, (0.35, 0.4)), (0, (0.7, 0.1))] {
                let si = set.interaction(&ray, &Hit { t: 5.0, u, v, prim });
                let [i0, i1, i2] = mesh.indices[prim as usize].map(|i| i as usize);
                let want = if normals.is_empty() {
                    si.ng
                } else if faceted {
                    normals[i0]
                } else {
                    ((1.0 - u - v) * normals[i0] + u * normals[i1] + v * normals[i2]).normalize()
                };
                assert_eq!(bits(si.ns), bits(want), "{normals:?}");
            }
        }
    }

    #[test]
    fn derivatives_follow_the_coordinate_set_asked_for() {
        // One triangle in the z = 0 plane: its first set has u along +x and v along +y, its
        // second u along −x and v along +y (mirrored); a mesh without a second set gives
        // its first for both.
        let positions = vec![Vec3::ZERO, Vec3::X, Vec3::Y];
        let mut mesh = Mesh {
            positions: positions.clone(),
            indices: vec![[0, 1, 2]],
            uvs: vec![Vec2::ZERO, Vec2::X, Vec2::Y],
            uvs1: vec![Vec2::X, Vec2::ZERO, Vec2::new(1.0, 1.0)],
            materials: vec![MaterialId(0)],
            ..Mesh::default()
        };
        let mut prims = PrimitiveSet::new(whitted_geom::TriangleTest::Watertight);
        let set = MeshSet::new(vec![mesh.clone()], &mut prims).unwrap();
        assert_eq!(set.derivatives(0, Vec3::Z, false), [Vec3::X, Vec3::Y]);
        assert_eq!(set.derivatives(0, Vec3::Z, true), [-Vec3::X, Vec3::Y]);
        mesh.uvs1.clear();
        let mut prims = PrimitiveSet::new(whitted_geom::TriangleTest::Watertight);
        let set = MeshSet::new(vec![mesh], &mut prims).unwrap();
        assert_eq!(set.derivatives(0, Vec3::Z, true), [Vec3::X, Vec3::Y]);
    }

    #[test]
    fn the_mesh_of_a_triangle_is_the_binary_searchs_for_few_and_many_meshes() {
        // Meshes of 0 to 4 triangles (empty ones repeat a first id), 1 to 40 of them.
        let mut state = 12345u32;
        for count in 1..=40 {
            let mut firsts = Vec::new();
            let mut next = 0u32;
            for _ in 0..count {
                firsts.push(next);
                state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                next += (state >> 28) % 5;
            }
            // The last mesh holds at least one triangle, so every id below `next` is one.
            next += 1;
            // No meshes: `mesh_of` reads only the ids.
            let set = MeshSet::with_first_triangles(Vec::new(), firsts.clone());
            assert_eq!(set.few_first.is_some(), count <= FEW_MESHES);
            for prim in 0..next {
                let want = firsts.partition_point(|&first| first <= prim) - 1;
                assert_eq!(set.mesh_of(prim), want, "{count} meshes, triangle {prim}");
            }
        }
    }
}
