//! Triangle meshes with optional per-vertex normals, texture coordinates and colours.

use crate::error::SceneError;
use crate::material::MaterialId;
use glam::{Affine3A, Vec2, Vec3, Vec4};

/// An indexed triangle mesh.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Per-vertex shading normals: empty, or one per position.
    pub normals: Vec<Vec3>,
    /// Per-vertex texture coordinates: empty, or one per position.
    pub uvs: Vec<Vec2>,
    /// A second set of per-vertex texture coordinates, for a texture that reads another
    /// set than `uvs` (a glTF emissive texture on another `TEXCOORD_n` than the base
    /// colour's): empty, or one per position.
    pub uvs1: Vec<Vec2>,
    /// Per-vertex colours (linear RGB) multiplying the material's diffuse texture (glTF's
    /// `COLOR_0`): empty, or one per position.
    pub colours: Vec<Vec3>,
    /// Per-vertex tangents for normal mapping (glTF's `TANGENT`): xyz along ∂p/∂u, w = ±1
    /// the bitangent's sign (B = w·N × T); empty, or one per position. Without them, a
    /// scene computes MikkTSpace tangents for meshes with normals and uv that a glTF-style
    /// normal map shades (`tangents.rs`); other meshes' tangents come from their triangles' uv.
    pub tangents: Vec<Vec4>,
    /// Triangles as indices into the vertex arrays; the front face is the side
    /// (p₁ − p₀) × (p₂ − p₀) points to.
    pub indices: Vec<[u32; 3]>,
    /// The material of the whole mesh (one entry) or of each triangle.
    pub materials: Vec<MaterialId>,
}

impl Mesh {
    /// The coordinate set a texture reads: the second (`uvs1`) if it asks for it
    /// (`second_set`) and the mesh has one, else the first (`uvs`, which may be empty), as
    /// the surface's `uv1` falls back to its `uv`.
    #[inline]
    #[must_use]
    pub fn uv_set(&self, second_set: bool) -> &[Vec2] {
        if second_set && !self.uvs1.is_empty() { &self.uvs1 } else { &self.uvs }
    }

    /// The material of triangle `i`.
    #[inline]
    #[must_use]
    pub fn material(&self, i: usize) -> MaterialId {
        if self.materials.len() == 1 { self.materials[0] } else { self.materials[i] }
    }

    /// Checks array lengths and indices.
    ///
    /// # Errors
    /// The first inconsistency.
    pub fn validate(&self) -> Result<(), SceneError> {
        let n = self.positions.len();
        if !self.normals.is_empty() && self.normals.len() != n {
            return Err(SceneError::Geometry(format!(
                "mesh has {} normals for {n} vertices",
                self.normals.len()
            )));
        }
        if !self.uvs.is_empty() && self.uvs.len() != n {
            return Err(SceneError::Geometry(format!(
                "mesh has {} texture coordinates for {n} vertices",
                self.uvs.len()
            )));
        }
        if !self.uvs1.is_empty() && self.uvs1.len() != n {
            return Err(SceneError::Geometry(format!(
                "mesh has {} second texture coordinates for {n} vertices",
                self.uvs1.len()
            )));
        }
        if !self.colours.is_empty() && self.colours.len() != n {
            return Err(SceneError::Geometry(format!(
                "mesh has {} colours for {n} vertices",
                self.colours.len()
            )));
        }
        if !self.tangents.is_empty() && self.tangents.len() != n {
            return Err(SceneError::Geometry(format!(
                "mesh has {} tangents for {n} vertices",
                self.tangents.len()
            )));
        }
        if self.materials.len() != 1 && self.materials.len() != self.indices.len() {
            return Err(SceneError::Geometry(format!(
                "mesh has {} materials for {} triangles",
                self.materials.len(),
                self.indices.len()
            )));
        }
        for (t, tri) in self.indices.iter().enumerate() {
            if let Some(i) = tri.iter().find(|&&i| i as usize >= n) {
                return Err(SceneError::Geometry(format!(
                    "triangle {t} uses vertex {i}, but the mesh has {n} vertices"
                )));
            }
        }
        Ok(())
    }

    /// Applies `world_from_object`: positions by the affine map, normals by the inverse
    /// transpose of its linear part. A mirroring map (negative determinant) also reverses
    /// the winding, so the front face stays on the same side of the surface.
    pub fn transform(&mut self, world_from_object: &Affine3A) {
        for p in &mut self.positions {
            *p = world_from_object.transform_point3(*p);
        }
        let normal_matrix = world_from_object.matrix3.inverse().transpose();
        for n in &mut self.normals {
            *n = normal_matrix.mul_vec3a((*n).into()).normalize_or_zero().into();
        }
        // Tangents are vectors: the linear part itself. A mirror reverses N × T against
        // the carried bitangent, so w flips with the winding.
        let flip = if world_from_object.matrix3.determinant() < 0.0 { -1.0 } else { 1.0 };
        for t in &mut self.tangents {
            let xyz = world_from_object.matrix3.mul_vec3a(t.truncate().into());
            *t = Vec3::from(xyz).normalize_or_zero().extend(t.w * flip);
        }
        if world_from_object.matrix3.determinant() < 0.0 {
            for t in &mut self.indices {
                t.swap(1, 2);
            }
        }
    }

    /// Sets each vertex normal to the normalised sum of the (area-weighted) normals of the
    /// triangles that use the vertex, for smooth shading of meshes that have none
    /// (Gouraud 1971; the area weighting falls out of summing unnormalised cross products).
    pub fn compute_vertex_normals(&mut self) {
        let mut sums = vec![Vec3::ZERO; self.positions.len()];
        for t in &self.indices {
            let [a, b, c] = t.map(|i| self.positions[i as usize]);
            let n = (b - a).cross(c - a);
            if n.is_finite() {
                for &i in t {
                    sums[i as usize] += n;
                }
            }
        }
        self.normals = sums.into_iter().map(Vec3::normalize_or_zero).collect();
    }

    /// The parallelogram `corner + s·edge_u + t·edge_v`, s, t ∈ [0, 1], as two triangles
    /// with uv = (s, t); its front face is the side edge_u × edge_v points to.
    #[must_use]
    pub fn quad(corner: Vec3, edge_u: Vec3, edge_v: Vec3, material: MaterialId) -> Self {
        Self {
            positions: vec![corner, corner + edge_u, corner + edge_u + edge_v, corner + edge_v],
            normals: Vec::new(),
            uvs: vec![Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(1.0, 1.0), Vec2::new(0.0, 1.0)],
            uvs1: Vec::new(),
            colours: Vec::new(),
            tangents: Vec::new(),
            indices: vec![[0, 1, 2], [0, 2, 3]],
            materials: vec![material],
        }
    }

    /// The axis-aligned box [min, max] as 12 outward-facing triangles, each face with its
    /// own uv square.
    #[must_use]
    pub fn cuboid(min: Vec3, max: Vec3, material: MaterialId) -> Self {
        let d = max - min;
        let (dx, dy, dz) = (Vec3::new(d.x, 0.0, 0.0), Vec3::new(0.0, d.y, 0.0), Vec3::new(0.0, 0.0, d.z));
        // Each face as (corner, edge_u, edge_v) with edge_u × edge_v pointing outward.
        let faces = [
            (min, dz, dy),      // −x
            (min + dx, dy, dz), // +x
            (min, dx, dz),      // −y
            (min + dy, dz, dx), // +y
            (min, dy, dx),      // −z
            (min + dz, dx, dy), // +z
        ];
        let mut mesh = Self { materials: vec![material], ..Self::default() };
        for (corner, eu, ev) in faces {
            let q = Self::quad(corner, eu, ev, material);
            let base = mesh.positions.len() as u32;
            mesh.positions.extend(q.positions);
            mesh.uvs.extend(q.uvs);
            mesh.indices.extend(q.indices.iter().map(|t| t.map(|i| i + base)));
        }
        mesh
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cuboid_faces_point_outward() {
        let min = Vec3::new(-1.0, -2.0, -3.0);
        let max = Vec3::new(2.0, 1.0, 0.5);
        let mut m = Mesh::cuboid(min, max, MaterialId(0));
        m.validate().unwrap();
        m.colours = vec![Vec3::ONE; 3];
        assert!(m.validate().unwrap_err().to_string().contains("3 colours for 24 vertices"));
        m.colours.clear();
        let centre = 0.5 * (min + max);
        assert_eq!(m.indices.len(), 12);
        for t in &m.indices {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            let n = (b - a).cross(c - a);
            assert!(n.dot((a + b + c) / 3.0 - centre) > 0.0);
        }
    }

    #[test]
    fn mirroring_transform_keeps_the_front_face_outward() {
        let mut m = Mesh::cuboid(Vec3::ZERO, Vec3::ONE, MaterialId(0));
        m.transform(&Affine3A::from_scale(Vec3::new(-1.0, 2.0, 1.0)));
        let centre = Vec3::new(-0.5, 1.0, 0.5);
        for t in &m.indices {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            assert!((b - a).cross(c - a).dot((a + b + c) / 3.0 - centre) > 0.0);
        }
    }

    #[test]
    fn computed_normals_follow_the_surface() {
        // A quad whose edges X × Z point down: every vertex normal is −y.
        let mut quad = Mesh::quad(Vec3::ZERO, Vec3::X, Vec3::Z, MaterialId(0));
        quad.compute_vertex_normals();
        assert_eq!(quad.normals, vec![Vec3::NEG_Y; 4]);
        // A tent of two quads sharing the ridge: ridge normals lean both ways equally.
        let mut tent = Mesh {
            positions: vec![
                Vec3::new(-1.0, 0.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(0.0, 1.0, -1.0),
            ],
            indices: vec![[0, 1, 3], [1, 2, 3]],
            materials: vec![MaterialId(0)],
            ..Mesh::default()
        };
        tent.compute_vertex_normals();
        assert!((tent.normals[1] - Vec3::Y).length() < 1e-6, "{}", tent.normals[1]);
        // The cuboid's faces have their own vertices: normals point outward.
        let mut m = Mesh::cuboid(Vec3::ZERO, Vec3::ONE, MaterialId(0));
        m.compute_vertex_normals();
        let centre = Vec3::splat(0.5);
        for (p, n) in m.positions.iter().zip(&m.normals) {
            assert!(n.dot(*p - centre) > 0.0);
        }
    }

    #[test]
    fn inconsistent_meshes_are_refused() {
        let mut m = Mesh::quad(Vec3::ZERO, Vec3::X, Vec3::Y, MaterialId(0));
        m.indices.push([0, 1, 7]);
        assert!(m.validate().unwrap_err().to_string().contains("vertex 7"));
        let mut m = Mesh::quad(Vec3::ZERO, Vec3::X, Vec3::Y, MaterialId(0));
        m.normals = vec![Vec3::Z];
        assert!(m.validate().is_err());
    }
}
