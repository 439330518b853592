//! Shapes: triangle and bilinear meshes, Loop subdivision surfaces, PLY meshes, spheres and disks, added under the
//! graphics state (transform, orientation, material, area light); and object instancing
//! (`ObjectBegin`, `ObjectEnd`, `ObjectInstance`).

use super::loop_subdiv::loop_subdivide;
use super::params::{Cursor, Params};
use super::{Attributes, Reader};
use crate::error::{FormatError, Location};
use crate::ply::read_ply;
use glam::{Vec2, Vec3};
use whitted_geom::Sphere;
use whitted_render::{Light, Material, MaterialId, Mesh, PrototypeId};

/// Shadow rays per shading point of every area light a pbrt scene makes (the command
/// line's `--light-samples` overrides it), the count its parallelogram and sphere lights
/// have always had.
pub(super) const AREA_LIGHT_SAMPLES: u32 = 16;

/// A shape recorded inside `ObjectBegin` … `ObjectEnd`, to be added per instance.
#[derive(Clone, Debug)]
pub(super) enum Prototype {
    Mesh(Mesh, Attributes),
    Sphere(f32, Attributes),
}

/// A named object: its shapes, and once first instanced, the scene's prototype of them.
#[derive(Clone, Debug)]
pub(super) struct Object {
    shapes: Vec<Prototype>,
    instanced: Option<PrototypeId>,
}

impl Object {
    /// Whether instances share one copy of the shapes: meshes only, none emitting. An
    /// area light is sampled over its world-space triangles and spheres are kept as
    /// spheres in world space, so those objects are copied per instance.
    fn shareable(&self) -> bool {
        self.shapes.iter().all(|s| matches!(s, Prototype::Mesh(_, a) if a.area_light.is_none()))
    }
}

impl Reader {
    /// A shape or instancing statement; `false` for another statement.
    pub(super) fn shape_statement(&mut self, name: &str, c: &mut Cursor) -> Result<bool, FormatError> {
        match name {
            "Shape" => {
                self.with_params(c, |r, kind, p, at| r.shape(&kind, p, at))?;
            }
            "ObjectBegin" => {
                let n = c.string()?;
                self.stack.push((self.attrs.clone(), c.start()));
                self.defining = Some((n, Vec::new()));
            }
            "ObjectEnd" => {
                let Some((n, shapes)) = self.defining.take() else {
                    return Err(c.error("ObjectEnd without ObjectBegin".into()));
                };
                self.objects.insert(n, Object { shapes, instanced: None });
                if let Some((saved, _)) = self.stack.pop() {
                    self.attrs = saved;
                }
            }
            "ObjectInstance" => {
                let n = c.string()?;
                let object = self
                    .objects
                    .get_mut(&n)
                    .ok_or_else(|| c.error(format!("ObjectInstance: no object named \"{n}\"")))?;
                let instance = self.attrs.ctm;
                if object.shareable() {
                    let id = match object.instanced {
                        Some(id) => id,
                        None => {
                            let meshes = object.shapes.iter().filter_map(object_space_mesh).collect();
                            let id =
                                self.builder.add_prototype(meshes).map_err(|e| c.error(e.to_string()))?;
                            object.instanced = Some(id);
                            id
                        }
                    };
                    let affine = glam::Affine3A::from_mat4(instance);
                    // The statement's line and column are found only for an error: finding
                    // them scans the text, and scenes place instances by the thousand.
                    return self
                        .builder
                        .add_instance(id, affine)
                        .map_err(|e| c.error(e.to_string()))
                        .map(|()| true);
                }
                let at = c.at();
                for s in object.shapes.clone() {
                    match s {
                        Prototype::Mesh(mut m, a) => {
                            let world = instance * a.ctm;
                            self.add_mesh_with(&mut m, &Attributes { ctm: world, ..a }, &at)?;
                        }
                        Prototype::Sphere(r, a) => {
                            let world = instance * a.ctm;
                            self.add_sphere_with(r, &Attributes { ctm: world, ..a }, &at)?;
                        }
                    }
                }
            }
            _ => return Ok(false),
        }
        Ok(true)
    }

    /// A `Shape` of `kind`: added to the scene, or to the object being defined.
    fn shape(&mut self, kind: &str, p: &Params, at: &Location) -> Result<(), FormatError> {
        // `Material ""` and `"interface"` are no surface: the shape only bounds a medium,
        // which a Whitted ray tracer does not render, so it is left out (rays pass).
        if self.no_surface.contains(&self.attrs.material) && self.attrs.area_light.is_none() {
            p.use_all();
            self.warn(
                "no surface",
                at,
                "shapes with Material \"\" or \"interface\" only bound a participating medium, which whitted does not render: they are left out".into(),
            );
            return Ok(());
        }
        let bad = |msg: String| FormatError::at(at.clone(), format!("Shape \"{kind}\": {msg}"));
        let mut mesh = match kind {
            "trianglemesh" | "bilinearmesh" => self.indexed_mesh(kind, p, &bad)?,
            "loopsubdiv" => {
                // pbrt-v4's loopsubdiv takes `P`, `indices` and `levels` (default 3).
                let (positions, indices) = control_mesh("loopsubdiv", p, &bad)?;
                let levels = p.int("levels", 3);
                let levels = u32::try_from(levels)
                    .map_err(|_| bad(format!("levels must be 0 or more, got {levels}")))?;
                let s = loop_subdivide(&positions, &indices, levels).map_err(bad)?;
                Mesh {
                    positions: s.positions,
                    normals: s.normals,
                    colours: Vec::new(),
                    tangents: Vec::new(),
                    indices: s.indices,
                    uvs: Vec::new(),
                    uvs1: Vec::new(),
                    materials: vec![self.attrs.material],
                }
            }
            "plymesh" => {
                let f = p.string("filename").ok_or_else(|| bad("needs \"string filename\"".into()))?;
                let file = self.base.join(f);
                if p.string("displacement").is_some() {
                    self.warn("plymesh displacement", at, "plymesh \"displacement\" is not applied".into());
                }
                let _ = p.float("edgelength", 1.0);
                let m = read_ply(&file).map_err(|e| match e {
                    FormatError::Io { message, .. } | FormatError::Invalid { message, .. } => {
                        FormatError::at(
                            at.clone(),
                            format!("Shape \"plymesh\": cannot read \"{}\": {message}", file.display()),
                        )
                    }
                    other => other,
                })?;
                Mesh { materials: vec![self.attrs.material], ..m }
            }
            "sphere" => {
                let radius = p.float("radius", 1.0);
                for partial in ["zmin", "zmax", "phimax"] {
                    if p.float_opt(partial).is_some() {
                        self.warn(
                            "partial sphere",
                            at,
                            format!("sphere \"{partial}\" is not supported; the whole sphere is used"),
                        );
                    }
                }
                if !(radius > 0.0 && radius.is_finite()) {
                    return Err(bad(format!("radius must be positive, got {radius}")));
                }
                if let Some((_, shapes)) = &mut self.defining {
                    shapes.push(Prototype::Sphere(radius, self.attrs.clone()));
                    return Ok(());
                }
                let attrs = self.attrs.clone();
                return self.add_sphere_with(radius, &attrs, at);
            }
            "disk" => {
                let (r, h, inner) =
                    (p.float("radius", 1.0), p.float("height", 0.0), p.float("innerradius", 0.0));
                let _ = p.float("phimax", 360.0);
                if !(r > 0.0 && r.is_finite() && inner >= 0.0 && inner < r) {
                    return Err(bad(format!("needs 0 ≤ innerradius < radius, got {inner} and {r}")));
                }
                disk(r, inner, h, self.attrs.material)
            }
            other => {
                p.use_all();
                self.warn(
                    &format!("shape {other}"),
                    at,
                    format!("Shape \"{other}\" is not supported; ignored"),
                );
                return Ok(());
            }
        };
        if let Some((_, shapes)) = &mut self.defining {
            shapes.push(Prototype::Mesh(mesh, self.attrs.clone()));
            return Ok(());
        }
        let attrs = self.attrs.clone();
        self.add_mesh_with(&mut mesh, &attrs, at)
    }

    /// A `trianglemesh` or `bilinearmesh` from `P`, `indices` (optional for a single
    /// triangle or patch), `N` and `uv`.
    fn indexed_mesh(
        &self,
        kind: &str,
        p: &Params,
        bad: &dyn Fn(String) -> FormatError,
    ) -> Result<Mesh, FormatError> {
        let (positions, indices) = control_mesh(kind, p, bad)?;
        let n = positions.len();
        let normals = p.vec3s("N").unwrap_or_default();
        let uvs = p.vec2s("uv").or_else(|| p.vec2s("st")).unwrap_or_default();
        if !normals.is_empty() && normals.len() != n {
            return Err(bad(format!("{} normals for {n} vertices", normals.len())));
        }
        if !uvs.is_empty() && uvs.len() != n {
            return Err(bad(format!("{} uv for {n} vertices", uvs.len())));
        }
        let _ = p.vec3s("S");
        let _ = p.ints("faceIndices");
        Ok(Mesh {
            positions,
            normals,
            uvs,
            uvs1: Vec::new(),
            colours: Vec::new(),
            tangents: Vec::new(),
            indices,
            materials: vec![self.attrs.material],
        })
    }

    /// Adds a mesh in object space under `a` (its transform, orientation and area light).
    fn add_mesh_with(&mut self, mesh: &mut Mesh, a: &Attributes, at: &Location) -> Result<(), FormatError> {
        place(mesh, a);
        if let Some((radiance, two_sided)) = a.area_light {
            let Some((corner, edge_u, edge_v)) = as_parallelogram(mesh) else {
                // Any other emitting mesh: a light sampled by area over its triangles.
                return self
                    .builder
                    .add_emitting_mesh(std::mem::take(mesh), radiance, two_sided, AREA_LIGHT_SAMPLES)
                    .map_err(|e| FormatError::at(at.clone(), e.to_string()));
            };
            let emits =
                Material { emission_two_sided: two_sided, ..Material::emitter("pbrt area light", radiance) };
            mesh.materials = vec![self.builder.add_material(emits)];
            let sides: &[bool] = if two_sided { &[false, true] } else { &[false] };
            for &flip in sides {
                let (u, v) = if flip { (edge_v, edge_u) } else { (edge_u, edge_v) };
                let light =
                    Light::Rect { corner, edge_u: u, edge_v: v, radiance, samples: AREA_LIGHT_SAMPLES };
                self.builder.add_light(light).map_err(|e| FormatError::at(at.clone(), e.to_string()))?;
            }
        }
        self.builder.add_mesh(std::mem::take(mesh)).map_err(|e| FormatError::at(at.clone(), e.to_string()))
    }

    /// Adds a sphere of `radius` in object space under `a`.
    fn add_sphere_with(&mut self, radius: f32, a: &Attributes, at: &Location) -> Result<(), FormatError> {
        let centre = a.ctm.transform_point3(Vec3::ZERO);
        let axes = [
            a.ctm.x_axis.truncate().length(),
            a.ctm.y_axis.truncate().length(),
            a.ctm.z_axis.truncate().length(),
        ];
        if (axes[0] - axes[1]).abs() > 1e-4 * axes[0] || (axes[0] - axes[2]).abs() > 1e-4 * axes[0] {
            self.warn(
                "ellipsoid",
                at,
                "a sphere under a non-uniform scale is rendered as a sphere of the mean radius".into(),
            );
        }
        let sphere = Sphere::new(centre, radius * (axes[0] + axes[1] + axes[2]) / 3.0);
        if let Some((radiance, two_sided)) = a.area_light {
            if two_sided || a.reverse_orientation {
                self.warn(
                    "sphere light inside",
                    at,
                    "an emitting sphere emits outward only: \"twosided\" and ReverseOrientation (emission inward) are not applied".into(),
                );
            }
            let light = Light::Sphere { sphere, radiance, samples: AREA_LIGHT_SAMPLES };
            return self
                .builder
                .add_visible_area_light(light)
                .map_err(|e| FormatError::at(at.clone(), e.to_string()));
        }
        self.builder.add_sphere(sphere, a.material).map_err(|e| FormatError::at(at.clone(), e.to_string()))
    }
}

/// Puts `mesh` under `a`'s transform and orientation.
fn place(mesh: &mut Mesh, a: &Attributes) {
    mesh.transform(&glam::Affine3A::from_mat4(a.ctm));
    // pbrt's geometric normal follows the shading normals when there are any, else the
    // winding, flipped by ReverseOrientation (pbrt-v4 §6.5.3).
    if a.reverse_orientation && mesh.normals.is_empty() {
        for t in &mut mesh.indices {
            t.swap(1, 2);
        }
    }
}

/// An object's mesh under its own transform and orientation (the object space that
/// instances place), as [`Reader::add_mesh_with`] would add it; `None` for other shapes.
fn object_space_mesh(shape: &Prototype) -> Option<Mesh> {
    let Prototype::Mesh(mesh, a) = shape else { return None };
    let mut mesh = mesh.clone();
    place(&mut mesh, a);
    Some(mesh)
}

/// The positions `P` and triangles of `indices` of a `trianglemesh`, `loopsubdiv` or
/// `bilinearmesh` (each patch p00 p10 p01 p11 as two triangles); `indices` may be left out
/// for a single triangle or patch.
fn control_mesh(
    kind: &str,
    p: &Params,
    bad: &dyn Fn(String) -> FormatError,
) -> Result<(Vec<Vec3>, Vec<[u32; 3]>), FormatError> {
    let positions = p.vec3s("P").ok_or_else(|| bad("needs \"point3 P\"".into()))?;
    let n = positions.len();
    let raw = p.ints("indices").map(<[f64]>::to_vec);
    let per = if kind == "bilinearmesh" { 4 } else { 3 };
    let raw = match raw {
        Some(r) => r,
        None if n == per => (0..per).map(|i| i as f64).collect(),
        None => return Err(bad("needs \"integer indices\"".into())),
    };
    if raw.len() % per != 0 {
        return Err(bad(format!("{} indices is not a multiple of {per}", raw.len())));
    }
    let check = |v: f64| -> Result<u32, FormatError> {
        if v >= 0.0 && (v as usize) < n && v.fract() == 0.0 {
            Ok(v as u32)
        } else {
            Err(bad(format!("index {v} is out of range (the mesh has {n} vertices)")))
        }
    };
    let mut indices = Vec::with_capacity(raw.len() / per * 2);
    for c in raw.chunks_exact(per) {
        if per == 3 {
            indices.push([check(c[0])?, check(c[1])?, check(c[2])?]);
        } else {
            let (a, b, cc, d) = (check(c[0])?, check(c[1])?, check(c[2])?, check(c[3])?);
            indices.push([a, b, d]);
            indices.push([a, d, cc]);
        }
    }
    Ok((positions, indices))
}

/// A disk (or annulus) of `radius` at z = `height` in the xy-plane, facing +z, as 64
/// triangles or quads.
fn disk(radius: f32, inner: f32, height: f32, material: MaterialId) -> Mesh {
    const SEGMENTS: u32 = 64;
    let mut m = Mesh { materials: vec![material], ..Mesh::default() };
    for k in 0..SEGMENTS {
        let phi = k as f32 / SEGMENTS as f32 * std::f32::consts::TAU;
        let (s, c) = phi.sin_cos();
        m.positions.push(Vec3::new(radius * c, radius * s, height));
        m.positions.push(Vec3::new(inner * c, inner * s, height));
        m.uvs.push(Vec2::new(k as f32 / SEGMENTS as f32, 0.0));
        m.uvs.push(Vec2::new(k as f32 / SEGMENTS as f32, 1.0));
    }
    for k in 0..SEGMENTS {
        let (o0, i0) = (2 * k, 2 * k + 1);
        let (o1, i1) = (2 * ((k + 1) % SEGMENTS), 2 * ((k + 1) % SEGMENTS) + 1);
        m.indices.push([i0, o0, o1]);
        if inner > 0.0 {
            m.indices.push([i0, o1, i1]);
        }
    }
    m
}

/// The mesh as a parallelogram (corner, edge_u, edge_v) with edge_u × edge_v on the side
/// its front faces look to, when it is two triangles spanning one.
fn as_parallelogram(mesh: &Mesh) -> Option<(Vec3, Vec3, Vec3)> {
    if mesh.indices.len() != 2 {
        return None;
    }
    let [a, b, c] = mesh.indices[0].map(|i| mesh.positions[i as usize]);
    let mut verts: Vec<Vec3> = mesh.indices.iter().flatten().map(|&i| mesh.positions[i as usize]).collect();
    verts.sort_by(|p, q| p.x.total_cmp(&q.x).then(p.y.total_cmp(&q.y)).then(p.z.total_cmp(&q.z)));
    verts.dedup();
    let verts: [Vec3; 4] = verts.try_into().ok()?;
    // The front normal: the first triangle's winding, or its shading normals.
    let mut n = (b - a).cross(c - a);
    if !mesh.normals.is_empty() {
        let ns = mesh.indices[0].iter().map(|&i| mesh.normals[i as usize]).fold(Vec3::ZERO, |x, y| x + y);
        if ns.dot(n) < 0.0 {
            n = -n;
        }
    }
    // Find a corner whose two neighbours span the other vertices: p0 + u + v = p3.
    for (corner, &p0) in verts.iter().enumerate() {
        // The others by position, not by value: 0 and -0 stay apart under the sort's total
        // order but compare equal (found by fuzzing).
        let others: Vec<Vec3> = (0..4).filter(|&k| k != corner).map(|k| verts[k]).collect();
        for (i, j, k) in [(0, 1, 2), (0, 2, 1), (1, 2, 0)] {
            let (u, v) = (others[i] - p0, others[j] - p0);
            let scale = u.length().max(v.length());
            if (p0 + u + v - others[k]).length() <= 1e-4 * scale && u.cross(v).length() > 0.0 {
                return Some(if u.cross(v).dot(n) >= 0.0 { (p0, u, v) } else { (p0, v, u) });
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pbrt::parse_pbrt;
    use std::path::Path;

    #[test]
    fn shapes_of_no_surface_are_left_out() {
        for material in [
            "Material \"\"",
            "Material \"interface\"",
            "MakeNamedMaterial \"box\" \"string type\" \"interface\"\nNamedMaterial \"box\"",
        ] {
            let text = format!(
                "WorldBegin\nShape \"sphere\" \"float radius\" 1\nAttributeBegin\n{material}\n\
                 Shape \"sphere\" \"float radius\" 3\nAttributeEnd\nShape \"sphere\" \"float radius\" 0.5\n"
            );
            let loaded = parse_pbrt(&text, Path::new("t.pbrt")).unwrap();
            let warned = loaded.warnings.0.iter().any(|w| w.to_string().contains("participating medium"));
            assert!(warned, "{material}: {:?}", loaded.warnings.0);
            // The medium's boundary is gone; the spheres before and after it stay.
            assert_eq!(loaded.builder.build().unwrap().primitives().len(), 2, "{material}");
        }
    }

    const TETRAHEDRON: &str =
        "\"point3 P\" [1 1 1 1 -1 -1 -1 1 -1 -1 -1 1] \"integer indices\" [0 1 2 0 3 1 0 2 3 1 3 2]";

    #[test]
    fn loopsubdiv_becomes_a_smooth_closed_mesh() {
        for (levels, triangles) in
            [("", 4 * 64), ("\"integer levels\" 0", 4), ("\"integer levels\" 2", 4 * 16)]
        {
            let text = format!("WorldBegin\nShape \"loopsubdiv\" {levels} {TETRAHEDRON}\n");
            let loaded = parse_pbrt(&text, Path::new("t.pbrt")).unwrap();
            assert!(loaded.warnings.0.is_empty(), "{:?}", loaded.warnings.0);
            let scene = loaded.builder.build().unwrap();
            let mesh = &scene.meshes()[0];
            // pbrt's default is 3 levels; V = 2 + F/2 for a closed genus-0 mesh.
            assert_eq!(
                (mesh.indices.len(), mesh.positions.len()),
                (triangles, 2 + triangles / 2),
                "{levels}"
            );
            assert_eq!(mesh.normals.len(), mesh.positions.len());
            // The control vertices' limit is v/5 (see loop_subdiv.rs).
            assert!((mesh.positions[0] - Vec3::splat(0.2)).length() < 1e-5, "{}", mesh.positions[0]);
        }
    }

    #[test]
    fn bad_loopsubdiv_is_a_located_error_and_unused_parameters_warn() {
        let text = format!("WorldBegin\n\nShape \"loopsubdiv\" \"integer levels\" -1 {TETRAHEDRON}\n");
        let e = parse_pbrt(&text, Path::new("t.pbrt")).unwrap_err().to_string();
        assert!(e.contains("t.pbrt:3:") && e.contains("levels must be 0 or more"), "{e}");
        let text =
            "WorldBegin\nShape \"loopsubdiv\" \"point3 P\" [0 0 0 1 0 0 0 1 0] \"integer indices\" [0 1 1]\n";
        let e = parse_pbrt(text, Path::new("t.pbrt")).unwrap_err().to_string();
        assert!(e.contains("t.pbrt:2:") && e.contains("twice"), "{e}");
        let text =
            format!("WorldBegin\nShape \"loopsubdiv\" {TETRAHEDRON} \"point2 uv\" [0 0 1 0 0 1 1 1]\n");
        let loaded = parse_pbrt(&text, Path::new("t.pbrt")).unwrap();
        assert!(
            loaded.warnings.0.iter().any(|w| w.to_string().contains("\"point2 uv\" is not used")),
            "{:?}",
            loaded.warnings.0
        );
    }

    #[test]
    fn a_mesh_area_light_lights_the_scene_and_keeps_its_sides() {
        let text = "WorldBegin\nAttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [2 2 2] \"float scale\" 1.5 \"bool twosided\" true\n\
                    Shape \"disk\" \"float radius\" 1\nAttributeEnd\n";
        let loaded = parse_pbrt(text, Path::new("t.pbrt")).unwrap();
        assert!(loaded.warnings.0.is_empty(), "{:?}", loaded.warnings.0);
        let scene = loaded.builder.build().unwrap();
        let [Light::Triangles { emitter, samples }] = scene.lights() else { panic!("{:?}", scene.lights()) };
        assert_eq!((emitter.radiance(), emitter.two_sided(), *samples), (Vec3::splat(3.0), true, 16));
        // The 64-gon's area: 64 · ½ · sin(2π/64).
        let area = 32.0 * (std::f32::consts::TAU / 64.0).sin();
        assert!((emitter.area() - area).abs() < 1e-4, "{}", emitter.area());
        let m = scene.material(scene.meshes()[0].material(0));
        assert!(m.emission == Vec3::splat(3.0) && m.emission_two_sided);
    }

    #[test]
    fn objects_of_meshes_are_instanced_once_and_objects_with_spheres_copied() {
        // Two objects, each instanced three times under a transform that holds at the
        // statement (Translate after the first instance moves the later ones); the
        // object's own Scale applies in object space. Then the ray at x = 5.25 meets the
        // second instance, in its object-space triangle [0,0.5]², at z = 0.
        let text = "WorldBegin\nObjectBegin \"quad\"\nScale 0.5 0.5 1\n\
                    Shape \"bilinearmesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0 1 1 0]\nObjectEnd\n\
                    ObjectBegin \"ball\"\nShape \"sphere\" \"float radius\" 0.25\nObjectEnd\n\
                    ObjectInstance \"quad\"\nObjectInstance \"ball\"\nTranslate 5 0 0\nObjectInstance \"quad\"\n\
                    ObjectInstance \"ball\"\nTranslate 5 0 0\nObjectInstance \"quad\"\nObjectInstance \"ball\"\n";
        let loaded = parse_pbrt(text, Path::new("t.pbrt")).unwrap();
        assert!(loaded.warnings.0.is_empty(), "{:?}", loaded.warnings.0);
        let scene = loaded.builder.build().unwrap();
        assert_eq!(
            (scene.instance_count(), scene.object_count(), scene.instanced_primitive_count()),
            (3, 1, 6)
        );
        assert_eq!((scene.primitives().sphere_count(), scene.primitives().len()), (3, 3));
        let accel = scene.build_accel(whitted_accel::AccelKind::Bvh, &whitted_accel::BuildParams::default());
        let ray = whitted_geom::Ray::new(Vec3::new(5.25, 0.4, 3.0), Vec3::NEG_Z);
        let hit = accel.closest_hit(&ray).unwrap();
        assert_eq!(scene.instance_of(hit.prim).map(|(k, _)| k), Some(1));
        let si = scene.interaction(&ray, &hit);
        assert!((si.p - Vec3::new(5.25, 0.4, 0.0)).length() < 1e-6 && si.ng.z.abs() > 0.999, "{si:?}");
        // Outside the scaled quad (its object space ends at 0.5) nothing is hit.
        let miss = whitted_geom::Ray::new(Vec3::new(5.75, 0.4, 3.0), Vec3::NEG_Z);
        assert!(accel.closest_hit(&miss).is_none());
    }

    #[test]
    fn each_instance_of_an_emitting_object_is_a_light() {
        let text = "WorldBegin\nObjectBegin \"lamp\"\nAreaLightSource \"diffuse\" \"rgb L\" [1 1 1]\n\
                    Shape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0]\nObjectEnd\n\
                    ObjectInstance \"lamp\"\nTranslate 5 0 0\nObjectInstance \"lamp\"\n";
        let loaded = parse_pbrt(text, Path::new("t.pbrt")).unwrap();
        assert!(loaded.warnings.0.is_empty(), "{:?}", loaded.warnings.0);
        let scene = loaded.builder.build().unwrap();
        let centres: Vec<Vec3> = scene
            .lights()
            .iter()
            .map(|l| match l {
                Light::Triangles { emitter, .. } => emitter.centroid(),
                other => panic!("{other:?}"),
            })
            .collect();
        let third = Vec3::new(1.0 / 3.0, 1.0 / 3.0, 0.0);
        assert_eq!(centres.len(), 2);
        assert!((centres[0] - third).length() < 1e-6 && (centres[1] - third - 5.0 * Vec3::X).length() < 1e-5);
    }

    #[test]
    fn an_inward_emitting_sphere_warns() {
        for inward in [
            "AreaLightSource \"diffuse\" \"bool twosided\" true",
            "AreaLightSource \"diffuse\"\nReverseOrientation",
        ] {
            let text = format!("WorldBegin\nAttributeBegin\n{inward}\nShape \"sphere\"\nAttributeEnd\n");
            let loaded = parse_pbrt(&text, Path::new("t.pbrt")).unwrap();
            assert!(
                loaded.warnings.0.iter().any(|w| w.to_string().contains("emits outward only")),
                "{inward}"
            );
            assert!(matches!(loaded.builder.build().unwrap().lights(), [Light::Sphere { .. }]));
        }
    }

    #[test]
    fn an_area_light_with_zero_and_negative_zero_corners_is_no_parallelogram() {
        // Found by fuzzing: 0 and -0 sort apart but compare equal, which left the
        // parallelogram search two corners short.
        let text = "WorldBegin\nAttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [1 1 1]\n\
                    Shape \"trianglemesh\" \"point3 P\" [0 0 0 -0 0 0 1 0 0 1 1 0] \"integer indices\" [0 1 2 0 2 3]\n\
                    AttributeEnd\n";
        let loaded = parse_pbrt(text, Path::new("t.pbrt")).unwrap();
        assert!(loaded.builder.build().is_ok());
        let mesh = Mesh {
            positions: vec![Vec3::ZERO, Vec3::new(-0.0, 0.0, 0.0), Vec3::X, Vec3::new(1.0, 1.0, 0.0)],
            indices: vec![[0, 1, 2], [0, 2, 3]],
            ..Mesh::default()
        };
        assert_eq!(as_parallelogram(&mesh), None);
    }
}
