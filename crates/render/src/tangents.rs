//! Per-vertex MikkTSpace tangents for normal-mapped meshes that have normals and uv but
//! no tangents (glTF 2.0 spec, §3.7.2.1: "When tangents are not specified, client
//! implementations SHOULD calculate tangents using default MikkTSpace algorithms with
//! the specified vertex positions, normals, and texture coordinates associated with the
//! normal texture"; Mikkelsen 2008, "Simulation of Wrinkled Surfaces Revisited", ch. 4).
//!
//! The algorithm is the `bevy_mikktspace` crate's, a safe port of Mikkelsen's reference C
//! implementation (github.com/mmikk/MikkTSpace) with its default features, which keep it
//! byte-identical to the C code that Blender and the glTF tools use, with the angular
//! grouping threshold disabled (`genTangSpaceDefault`). It returns one tangent per face
//! corner (xyz a unit vector in the plane of the corner's normal, w = ±1 the bitangent's
//! sign, B = w·N × T); whitted's mesh holds one per vertex, so the corners of a vertex
//! that agree (bit for bit: MikkTSpace writes one value per vertex group) share it, and a
//! vertex whose corners disagree (a uv mirror seam, or a crease between groups) is
//! de-indexed: a copy of it for every other tangent, the triangles that use that tangent
//! renumbered to the copy. Nothing else about the mesh changes.
//!
//! A corner MikkTSpace leaves without a tangent (a triangle with degenerate uv or area and
//! no healthy neighbour to inherit from), or with one that is not a finite unit vector,
//! takes the triangle's ∂p/∂u made perpendicular to the corner's normal and the uv's
//! handedness (the renderer's own fallback, `bump::triangle_derivatives` and
//! `normal_map::handedness`), else any unit vector perpendicular to the normal: every
//! tangent is finite and of unit length.

use crate::bump::triangle_derivatives;
use crate::error::SceneError;
use crate::mesh::Mesh;
use crate::normal_map::handedness;
use bevy_mikktspace::{Geometry, TangentSpace};
use glam::{Affine2, Vec2, Vec3, Vec4};
use std::collections::HashMap;

/// The coordinates a material's normal map reads: the mesh's first set (`Mesh::uvs`) or
/// its second (`Mesh::uvs1`; the first for a mesh without), through the map's own
/// transform of them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct MapCoords {
    /// The map's uv from the set's.
    pub(crate) uv_from_surface: Affine2,
    /// Whether the set is the second.
    pub(crate) second_set: bool,
}

impl MapCoords {
    /// The first set, through `uv_from_surface`.
    #[cfg(test)]
    pub(crate) const fn first(uv_from_surface: Affine2) -> Self {
        Self { uv_from_surface, second_set: false }
    }
}

/// Whether `mesh` needs computed tangents: it has normals and uv, no tangents, and some
/// triangle's material has a normal map with glTF's bitangent rule (`maps[material]` is
/// `Some`, the coordinates the map reads).
pub(crate) fn needs_tangents(mesh: &Mesh, maps: &[Option<MapCoords>]) -> bool {
    mesh.tangents.is_empty()
        && !mesh.normals.is_empty()
        && !mesh.uvs.is_empty()
        && mesh.materials.iter().any(|m| maps.get(m.0 as usize).is_some_and(Option::is_some))
}

/// The mesh seen by MikkTSpace: its triangles' corners, each corner's uv in the normal
/// map's coordinates, and the tangents it writes back per corner.
struct Corners<'a> {
    mesh: &'a Mesh,
    uvs: Vec<Vec2>,
    out: Vec<Option<Vec4>>,
}

impl Corners<'_> {
    fn vertex(&self, face: usize, vert: usize) -> usize {
        self.mesh.indices[face][vert] as usize
    }
}

impl Geometry for Corners<'_> {
    fn num_faces(&self) -> usize {
        self.mesh.indices.len()
    }

    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }

    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.mesh.positions[self.vertex(face, vert)].to_array()
    }

    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        self.mesh.normals[self.vertex(face, vert)].normalize_or_zero().to_array()
    }

    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        self.uvs[3 * face + vert].to_array()
    }

    fn set_tangent(&mut self, tangent_space: Option<TangentSpace>, face: usize, vert: usize) {
        self.out[3 * face + vert] = tangent_space.map(|t| Vec4::from(t.tangent_encoded()));
    }
}

/// Computes `mesh`'s tangents with MikkTSpace (see the module's comment), the uv of each
/// triangle in the coordinates of its material's normal map (`maps[material]`: the set it
/// reads, through its map; the first set as it is where `None`). The mesh must have
/// normals and uv and be valid ([`Mesh::validate`]).
///
/// # Errors
/// De-indexing would take the mesh past 2³² vertices.
pub(crate) fn add_mikktspace_tangents(mesh: &mut Mesh, maps: &[Option<MapCoords>]) -> Result<(), SceneError> {
    let uvs = mesh
        .indices
        .iter()
        .enumerate()
        .flat_map(|(f, tri)| {
            let coords = maps.get(mesh.material(f).0 as usize).copied().flatten();
            let map = coords.map_or(Affine2::IDENTITY, |c| c.uv_from_surface);
            let set = mesh.uv_set(coords.is_some_and(|c| c.second_set));
            tri.map(|i| map.transform_point2(set[i as usize]))
        })
        .collect();
    let mut corners = Corners { mesh, uvs, out: vec![None; 3 * mesh.indices.len()] };
    // Inputs that are not finite could upset the welding's sort: every corner then takes
    // the fallback instead.
    let finite = mesh.positions.iter().all(|p| p.is_finite())
        && mesh.normals.iter().all(|n| n.is_finite())
        && corners.uvs.iter().all(|uv| uv.is_finite());
    if finite {
        // The crate's error type has no variants (it "reserves the right" to add some):
        // on one, the fallback below stands for every corner.
        if bevy_mikktspace::generate_tangents(&mut corners).is_err() {
            corners.out.fill(None);
        }
    }
    let Corners { uvs, out, .. } = corners;
    let tangents: Vec<Vec4> =
        out.iter().enumerate().map(|(c, t)| checked(mesh, &uvs, c / 3, c % 3, *t)).collect();
    weld_or_split(mesh, &tangents)
}

/// The tangent of corner `vert` of triangle `face`: MikkTSpace's `t` if it is a finite
/// unit vector with w = ±1, else the fallback of the module's comment.
fn checked(mesh: &Mesh, uvs: &[Vec2], face: usize, vert: usize, t: Option<Vec4>) -> Vec4 {
    let n = mesh.normals[mesh.indices[face][vert] as usize].normalize_or_zero();
    if let Some(t) = t {
        let xyz = t.truncate();
        if xyz.is_finite() && (xyz.length() - 1.0).abs() < 1e-3 && t.w.abs() == 1.0 {
            return xyz.normalize().extend(t.w);
        }
    }
    let p = mesh.indices[face].map(|i| mesh.positions[i as usize]);
    let uv = [uvs[3 * face], uvs[3 * face + 1], uvs[3 * face + 2]];
    let ng = (p[1] - p[0]).cross(p[2] - p[0]).try_normalize().unwrap_or(n);
    let [dpdu, dpdv] = triangle_derivatives(p, uv, ng);
    let sign = handedness(n, dpdu, dpdv);
    let along = |t: Vec3| (t - n.dot(t) * n).try_normalize();
    let xyz = along(dpdu)
        .or_else(|| n.try_normalize().map(Vec3::any_orthonormal_vector))
        .filter(|t| t.is_finite())
        .unwrap_or(Vec3::X);
    xyz.extend(sign)
}

/// Stores one tangent per vertex from the per-corner `tangents`: a vertex's first tangent
/// (in corner order) stays on it, each other distinct one goes to a copy of the vertex
/// that the corners with it are renumbered to. Unused vertices take +x, w = 1.
fn weld_or_split(mesh: &mut Mesh, tangents: &[Vec4]) -> Result<(), SceneError> {
    let n = mesh.positions.len();
    let mut per_vertex: Vec<Option<Vec4>> = vec![None; n];
    let mut copies: HashMap<(u32, [u32; 4]), u32> = HashMap::new();
    let mut extra: Vec<(usize, Vec4)> = Vec::new();
    for (c, &t) in tangents.iter().enumerate() {
        let (f, k) = (c / 3, c % 3);
        let i = mesh.indices[f][k];
        let bits = t.to_array().map(f32::to_bits);
        match per_vertex[i as usize] {
            None => per_vertex[i as usize] = Some(t),
            Some(own) if own.to_array().map(f32::to_bits) == bits => {}
            Some(_) => {
                let next = n + extra.len();
                let copy = match copies.get(&(i, bits)) {
                    Some(&copy) => copy,
                    None => {
                        let copy = u32::try_from(next).map_err(|_| {
                            SceneError::Geometry(format!(
                                "a mesh of {n} vertices needs more than 2^32 vertices for its tangents"
                            ))
                        })?;
                        copies.insert((i, bits), copy);
                        extra.push((i as usize, t));
                        copy
                    }
                };
                mesh.indices[f][k] = copy;
            }
        }
    }
    let mut out: Vec<Vec4> =
        per_vertex.into_iter().map(|t| t.unwrap_or(Vec4::new(1.0, 0.0, 0.0, 1.0))).collect();
    for &(i, t) in &extra {
        mesh.positions.push(mesh.positions[i]);
        mesh.normals.push(mesh.normals[i]);
        mesh.uvs.push(mesh.uvs[i]);
        if !mesh.uvs1.is_empty() {
            mesh.uvs1.push(mesh.uvs1[i]);
        }
        if !mesh.colours.is_empty() {
            mesh.colours.push(mesh.colours[i]);
        }
        out.push(t);
    }
    mesh.tangents = out;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::MaterialId;
    use proptest::prelude::*;

    const MAP: [Option<MapCoords>; 1] = [Some(MapCoords::first(Affine2::IDENTITY))];

    fn with_normals(mut mesh: Mesh) -> Mesh {
        mesh.compute_vertex_normals();
        mesh
    }

    fn assert_unit_and_close(t: Vec4, want: Vec4) {
        assert!((t - want).abs().max_element() < 1e-5, "{t} against {want}");
    }

    #[test]
    fn a_uv_mapped_plane_gets_the_direction_of_increasing_u_and_w_plus_one() {
        // A tilted parallelogram: u along edge_u, v along edge_v.
        let (eu, ev) = (Vec3::new(2.0, 0.0, 1.0), Vec3::new(0.0, 1.5, 0.0));
        let mut mesh = with_normals(Mesh::quad(Vec3::ZERO, eu, ev, MaterialId(0)));
        assert!(needs_tangents(&mesh, &MAP));
        add_mikktspace_tangents(&mut mesh, &MAP).unwrap();
        assert_eq!(mesh.positions.len(), 4, "no vertex is split on a plane");
        for &t in &mesh.tangents {
            assert_unit_and_close(t, eu.normalize().extend(1.0));
        }
        assert!(!needs_tangents(&mesh, &MAP));
    }

    #[test]
    fn mirrored_uv_get_w_minus_one_and_a_uv_turn_turns_the_tangent() {
        // u runs along −x: T = −x, and B = +y = −(N × T), so w = −1.
        let mut mesh = with_normals(Mesh::quad(Vec3::ZERO, Vec3::X, Vec3::Y, MaterialId(0)));
        mesh.uvs = vec![Vec2::new(1.0, 0.0), Vec2::new(0.0, 0.0), Vec2::new(0.0, 1.0), Vec2::new(1.0, 1.0)];
        add_mikktspace_tangents(&mut mesh, &MAP).unwrap();
        for &t in &mesh.tangents {
            assert_unit_and_close(t, Vec4::new(-1.0, 0.0, 0.0, -1.0));
        }
        // The normal map's coordinates a quarter turn from the mesh's (u' = −v, v' = u):
        // u' grows along −y.
        let mut mesh = with_normals(Mesh::quad(Vec3::ZERO, Vec3::X, Vec3::Y, MaterialId(0)));
        let turn = [Some(MapCoords::first(Affine2::from_angle(std::f32::consts::FRAC_PI_2)))];
        add_mikktspace_tangents(&mut mesh, &turn).unwrap();
        for &t in &mesh.tangents {
            assert_unit_and_close(t, Vec4::new(0.0, -1.0, 0.0, 1.0));
        }
    }

    #[test]
    fn a_cubes_faces_get_their_own_u_directions() {
        let mut mesh = with_normals(Mesh::cuboid(Vec3::splat(-1.0), Vec3::ONE, MaterialId(0)));
        // Flat faces (each face has its own four vertices): the face's normal.
        for tri in mesh.indices.clone() {
            let [a, b, c] = tri.map(|i| mesh.positions[i as usize]);
            for i in tri {
                mesh.normals[i as usize] = (b - a).cross(c - a).normalize();
            }
        }
        add_mikktspace_tangents(&mut mesh, &MAP).unwrap();
        for tri in &mesh.indices {
            let p = tri.map(|i| mesh.positions[i as usize]);
            let uv = tri.map(|i| mesh.uvs[i as usize]);
            let ng = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
            let [dpdu, _] = triangle_derivatives(p, uv, ng);
            for &i in tri {
                assert_unit_and_close(mesh.tangents[i as usize], dpdu.normalize().extend(1.0));
            }
        }
    }

    #[test]
    fn corners_that_disagree_split_their_vertex_and_keep_the_surface() {
        // Two triangles sharing the edge x = 0, uv mirrored across it (u = |x|): the
        // shared vertices have T = +x on one side and −x (w = −1) on the other.
        let mut mesh = Mesh {
            positions: vec![
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(-1.0, 0.0, 0.0),
            ],
            uvs: vec![Vec2::new(0.0, 0.0), Vec2::new(0.0, 1.0), Vec2::new(1.0, 0.0), Vec2::new(1.0, 0.0)],
            indices: vec![[0, 2, 1], [0, 1, 3]],
            materials: vec![MaterialId(0)],
            colours: vec![Vec3::ONE; 4],
            ..Mesh::default()
        };
        mesh.compute_vertex_normals();
        let before = mesh.clone();
        add_mikktspace_tangents(&mut mesh, &MAP).unwrap();
        mesh.validate().unwrap();
        assert_eq!(mesh.positions.len(), 6, "both vertices on the seam split");
        for (t, (old, new)) in before.indices.iter().zip(&mesh.indices).enumerate() {
            for k in 0..3 {
                let (o, n) = (old[k] as usize, new[k] as usize);
                assert_eq!(before.positions[o], mesh.positions[n]);
                assert_eq!(before.uvs[o], mesh.uvs[n]);
                assert_eq!(before.normals[o], mesh.normals[n]);
                let want =
                    if t == 0 { Vec4::new(1.0, 0.0, 0.0, 1.0) } else { Vec4::new(-1.0, 0.0, 0.0, -1.0) };
                assert_unit_and_close(mesh.tangents[n], want);
            }
        }
    }

    #[test]
    fn degenerate_uv_and_triangles_give_finite_unit_tangents() {
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(2.0, 0.0, 0.0)];
        for uvs in [vec![Vec2::ZERO; 4], vec![Vec2::ZERO, Vec2::X, Vec2::X * 2.0, Vec2::X * 3.0]] {
            // A proper triangle and one with its vertices on a line.
            let mut mesh = Mesh {
                positions: p.clone(),
                uvs,
                indices: vec![[0, 1, 2], [0, 1, 3]],
                materials: vec![MaterialId(0)],
                ..Mesh::default()
            };
            mesh.normals = vec![Vec3::Z; 4];
            add_mikktspace_tangents(&mut mesh, &MAP).unwrap();
            for t in &mesh.tangents {
                assert!(t.is_finite() && (t.truncate().length() - 1.0).abs() < 1e-5, "{t}");
                assert!(t.truncate().dot(Vec3::Z).abs() < 1e-5 && t.w.abs() == 1.0, "{t}");
            }
        }
    }

    #[test]
    fn only_normal_mapped_meshes_with_normals_and_uv_need_tangents() {
        let quad = with_normals(Mesh::quad(Vec3::ZERO, Vec3::X, Vec3::Y, MaterialId(1)));
        assert!(!needs_tangents(&quad, &[Some(MapCoords::first(Affine2::IDENTITY)), None]));
        assert!(needs_tangents(&quad, &[None, Some(MapCoords::first(Affine2::IDENTITY))]));
        let bare = Mesh { normals: Vec::new(), ..quad.clone() };
        assert!(!needs_tangents(&bare, &[None, Some(MapCoords::first(Affine2::IDENTITY))]));
        let given = Mesh { tangents: vec![Vec4::Y.with_w(1.0); 4], ..quad };
        assert!(!needs_tangents(&given, &[None, Some(MapCoords::first(Affine2::IDENTITY))]));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]
        /// Any valid mesh, however degenerate (repeated corners, shared positions, NaN),
        /// gets one finite unit tangent per vertex and keeps its triangles' data.
        #[test]
        fn any_mesh_gets_finite_unit_tangents(
            points in prop::collection::vec((0u8..3, 0u8..3, 0u8..2, 0u8..3, 0u8..3), 1..12),
            tris in prop::collection::vec((0usize..12, 0usize..12, 0usize..12), 0..16),
            nan in any::<bool>(),
        ) {
            let n = points.len();
            let mut mesh = Mesh {
                positions: points.iter().map(|&(x, y, z, _, _)| Vec3::new(x.into(), y.into(), z.into())).collect(),
                uvs: points.iter().map(|&(_, _, _, u, v)| Vec2::new(u.into(), v.into()) * 0.5).collect(),
                indices: tris.iter().map(|&(a, b, c)| [a % n, b % n, c % n].map(|i| i as u32)).collect(),
                materials: vec![MaterialId(0)],
                ..Mesh::default()
            };
            mesh.compute_vertex_normals();
            if nan {
                mesh.positions[0].x = f32::NAN;
            }
            let before = mesh.clone();
            add_mikktspace_tangents(&mut mesh, &MAP).unwrap();
            prop_assert!(mesh.validate().is_ok());
            prop_assert_eq!(mesh.tangents.len(), mesh.positions.len());
            for t in &mesh.tangents {
                prop_assert!(t.is_finite() && (t.truncate().length() - 1.0).abs() < 1e-4 && t.w.abs() == 1.0);
            }
            for (old, new) in before.indices.iter().zip(&mesh.indices) {
                for k in 0..3 {
                    prop_assert_eq!(before.uvs[old[k] as usize], mesh.uvs[new[k] as usize]);
                }
            }
        }
    }
}
