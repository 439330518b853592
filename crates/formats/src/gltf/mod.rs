//! glTF 2.0 scenes (`.gltf` with external or embedded base64 buffers, `.glb`), through
//! the `gltf` crate: the node hierarchy, triangle meshes, perspective and orthographic
//! cameras, `KHR_lights_punctual`, and metallic-roughness materials with
//! `KHR_materials_transmission`, `KHR_materials_ior`, `KHR_materials_emissive_strength`
//! and `KHR_texture_transform`, normal textures (with `TANGENT`), and `COLOR_0` vertex
//! colours. A mesh that several nodes
//! place becomes instances of one object.

mod check;
mod default_light;
mod texcoord;

use crate::error::{FormatError, Warnings};
use crate::image_io::srgb_to_linear;
use crate::loaded::LoadedScene;
use glam::{Mat4, Vec2, Vec3, Vec4};
use std::path::Path;
use std::sync::Arc;
use whitted_geom::Aabb;
use whitted_render::{
    AlphaMask, Bitangent, Camera, Dielectric, EmissionMap, Image, Light, Material, MaterialId, Mesh,
    MetalRough, MirrorFresnel, NormalMap, Projection, PrototypeId, SceneBuilder, Texture,
};

/// The most vertices or indices a glTF primitive may have: checked before reading, as
/// a guard on top of the crate's own accessor bounds checks.
const MAX_ELEMENTS: usize = 1 << 28;

fn bad(path: &Path, message: impl Into<String>) -> FormatError {
    FormatError::invalid(path, message)
}

/// Reads the glTF 2.0 file at `path`.
///
/// # Errors
/// The file or a buffer or image it names cannot be read, the document is not valid
/// glTF, or a primitive's data is inconsistent (indices out of range, mismatched counts).
pub fn load_gltf(path: &Path) -> Result<LoadedScene, FormatError> {
    let bytes = std::fs::read(path).map_err(|e| FormatError::io(path, &e))?;
    crate::io::note_input(path);
    parse_gltf(&bytes, path)
}

/// Notes the external files (buffers and images by URI; not `data:` URIs) that
/// `document` names, as inputs of the scene (glTF 2.0 specification, §2.8 "URIs": relative
/// to the document, percent-encoded as RFC 3986 §2.1 says).
fn note_external_files(document: &gltf::Document, base: &Path) {
    let buffers = document.buffers().filter_map(|b| match b.source() {
        gltf::buffer::Source::Uri(uri) => Some(uri),
        gltf::buffer::Source::Bin => None,
    });
    let images = document.images().filter_map(|i| match i.source() {
        gltf::image::Source::Uri { uri, .. } => Some(uri),
        gltf::image::Source::View { .. } => None,
    });
    for uri in buffers.chain(images).filter(|u| !u.starts_with("data:")) {
        crate::io::note_input(&base.join(percent_decoded(uri)));
    }
}

/// `uri` with its `%XX` escapes decoded (RFC 3986 §2.1); a malformed escape stays as it is.
fn percent_decoded(uri: &str) -> String {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = bytes.get(i + 1..i + 3).and_then(|h| std::str::from_utf8(h).ok());
        match hex.and_then(|h| u8::from_str_radix(h, 16).ok()) {
            Some(b) if bytes[i] == b'%' => {
                out.push(b);
                i += 3;
            }
            _ => {
                out.push(bytes[i]);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Reads a glTF 2.0 document from `bytes` (`.gltf` JSON or `.glb`); `path` names it in
/// messages and external buffers and images resolve from its folder.
///
/// # Errors
/// As [`load_gltf`].
pub fn parse_gltf(bytes: &[u8], path: &Path) -> Result<LoadedScene, FormatError> {
    check_document(bytes, path)?;
    let base = path.parent().unwrap_or(Path::new(""));
    let gltf_file =
        gltf::Gltf::from_slice(bytes).map_err(|e| bad(path, format!("not a valid glTF 2.0 file: {e}")))?;
    let import_error = |e: gltf::Error| match e {
        gltf::Error::Io(io) => FormatError::io(path, &io),
        other => bad(path, format!("not a valid glTF 2.0 file: {other}")),
    };
    let buffers = gltf::import_buffers(&gltf_file.document, Some(base), gltf_file.blob.clone())
        .map_err(import_error)?;
    let images = gltf::import_images(&gltf_file.document, Some(base), &buffers).map_err(import_error)?;
    note_external_files(&gltf_file.document, base);
    let doc = gltf_file.document;
    let mut b = SceneBuilder::new();
    let mut warnings = Warnings::default();
    b.settings.ambient = Vec3::splat(0.03);
    b.settings.background = Vec3::splat(0.05);
    b.film.width = 1024;
    b.film.height = 768;

    // Materials, by glTF index; the default material last.
    let textures: Vec<Option<Arc<Image>>> = images.iter().map(image_of).collect();
    // Normal textures are linear (glTF 2.0 spec, §3.9.3): decoded apart, only those used.
    let normal_sources: Vec<usize> =
        doc.materials().filter_map(|m| m.normal_texture().map(|n| n.texture().source().index())).collect();
    let normal_images: Vec<Option<Arc<Image>>> = images
        .iter()
        .enumerate()
        .map(|(i, d)| if normal_sources.contains(&i) { decode(d, false) } else { None })
        .collect();
    let alphas: Vec<Option<Arc<Image>>> = images.iter().map(alpha_of).collect();
    let mut materials: Vec<MaterialId> = Vec::new();
    for m in doc.materials() {
        let mut mat = material(&m, &textures, &mut warnings, path);
        mat.alpha_mask = alpha_mask(&m, &alphas);
        mat.normal_map = normal_map(&m, &normal_images, &mut warnings, path);
        mat.validate().map_err(|e| bad(path, e.to_string()))?;
        materials.push(b.add_material(mat));
    }
    // glTF 2.0 spec, §3.9 "Default Material": every factor at its default (a white
    // metal, metallic = roughness = 1).
    let default_mr = MetalRough { metallic: 1.0, roughness: 1.0 };
    let default = b.add_material(Material {
        exponent: default_mr.phong_exponent(),
        metal_rough: Some(default_mr),
        ..Material::matte("glTF default", Vec3::ONE)
    });

    let scene = doc
        .default_scene()
        .or_else(|| doc.scenes().next())
        .ok_or_else(|| bad(path, "the file has no scene"))?;
    let meshes = doc.meshes().len();
    let mut nodes = Nodes {
        b,
        warnings,
        buffers: &buffers,
        materials,
        default,
        path,
        uses: vec![0; meshes],
        objects: vec![None; meshes],
    };
    let (camera, bounds) = nodes.add(&scene)?;
    let Nodes { mut b, mut warnings, .. } = nodes;
    let mut framed = None;
    match camera {
        Some((c, aspect)) => {
            framed = Some(c);
            b.set_camera(c);
            if let Some(a) = aspect.filter(|a| a.is_finite() && *a > 0.0) {
                b.film.height = ((1024.0 / a).round() as u32).clamp(1, whitted_render::film::MAX_IMAGE_SIDE);
            }
        }
        None if !bounds.is_empty() => {
            let (c, r) = (bounds.centroid(), (0.5 * bounds.diagonal().length()).max(1e-6));
            let eye = c + Vec3::new(0.45, 0.35, 1.0).normalize() * r * 3.0;
            let cam = Camera::new(eye, c, Vec3::Y, Projection::Perspective { fov_degrees: 40.0 })
                .map_err(|e| bad(path, e.to_string()))?;
            framed = Some(cam);
            b.set_camera(cam);
            warnings.push(format!("{}: no camera; one frames the scene's bounds", path.display()));
        }
        None => {}
    }
    // Nothing is left out silently: a still renderer shows the rest pose (glTF 2.0 §3.11:
    // without animation, nodes keep their own transforms; a skinned mesh its bind pose).
    let unused = [
        (doc.animations().len(), "animations are not played: the rest pose is rendered"),
        (doc.skins().len(), "skins are not applied: skinned meshes keep their bind pose"),
        (
            doc.meshes().flat_map(|m| m.primitives()).filter(|p| p.morph_targets().next().is_some()).count(),
            "morph targets are not applied: the meshes' base shapes are rendered",
        ),
    ];
    for (count, what) in unused.into_iter().filter(|&(count, _)| count > 0) {
        warnings.push(format!("{}: {what} ({count} in the file)", path.display()));
    }
    if b.materials().is_empty() || doc.meshes().len() == 0 {
        warnings.push(format!("{}: the scene has no meshes", path.display()));
    }
    // Most glTF files carry no light: viewers supply one, and so does the caller.
    let default_lighting = match framed {
        Some(cam) if b.lights().is_empty() => Some(default_light::default_lighting(&cam)),
        _ => None,
    };
    Ok(LoadedScene {
        builder: b,
        output: None,
        exposure: 0.0,
        warnings,
        default_lighting,
        inputs: Vec::new(),
    })
}

/// Checks what the `gltf` crate would panic on or report without naming it: the document's
/// references and layout ([`check`]), its version, and that its external files exist.
fn check_document(bytes: &[u8], path: &Path) -> Result<(), FormatError> {
    let json =
        check::document_json(bytes).map_err(|e| bad(path, format!("not a valid glTF 2.0 file: {e}")))?;
    check::check_references(&json)
        .and_then(|()| check::check_layout(&json))
        .map_err(|e| bad(path, format!("not a valid glTF 2.0 file: {e}")))?;
    let version = json.pointer("/asset/version").and_then(serde_json::Value::as_str).unwrap_or("");
    if !version.starts_with("2.") {
        return Err(bad(path, format!("glTF version \"{version}\" is not supported (expected 2.x)")));
    }
    // Name a missing external buffer or image file (the crate's error does not).
    let dir = path.parent().unwrap_or(Path::new(""));
    for key in ["buffers", "images"] {
        for item in json.get(key).and_then(serde_json::Value::as_array).into_iter().flatten() {
            if let Some(uri) = item.get("uri").and_then(serde_json::Value::as_str)
                && !uri.starts_with("data:")
            {
                let file = dir.join(uri);
                if !file.exists() {
                    return Err(bad(
                        path,
                        format!(
                            "the {} \"{}\" cannot be read: file not found",
                            &key[..key.len() - 1],
                            file.display()
                        ),
                    ));
                }
            }
        }
    }
    Ok(())
}

/// The first camera of the node hierarchy, with its aspect ratio if it gives one.
type FirstCamera = Option<(Camera, Option<f32>)>;

/// The scene being built from a document's node hierarchy.
struct Nodes<'a> {
    b: SceneBuilder,
    warnings: Warnings,
    buffers: &'a [gltf::buffer::Data],
    /// The scene's material of each glTF material, and the one for primitives without.
    materials: Vec<MaterialId>,
    default: MaterialId,
    path: &'a Path,
    /// How many nodes of the scene place each glTF mesh.
    uses: Vec<u32>,
    /// The object of each mesh placed more than once, with its object-space box, once read.
    objects: Vec<Option<(PrototypeId, Aabb)>>,
}

/// The scene's nodes depth first, each before its children and siblings in document
/// order (so the first camera met is the first in the file), with its world transform.
fn walk_nodes<'d>(
    scene: &gltf::Scene<'d>,
    path: &Path,
    mut visit: impl FnMut(&gltf::Node<'d>, Mat4) -> Result<(), FormatError>,
) -> Result<(), FormatError> {
    let roots: Vec<gltf::Node<'d>> = scene.nodes().collect();
    let mut stack: Vec<(gltf::Node<'d>, Mat4, usize)> =
        roots.into_iter().rev().map(|n| (n, Mat4::IDENTITY, 0)).collect();
    while let Some((node, parent, depth)) = stack.pop() {
        if depth > 256 {
            return Err(bad(path, "the node hierarchy is nested more than 256 deep"));
        }
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if !world.is_finite() {
            return Err(bad(path, format!("node {} has a non-finite transform", node.index())));
        }
        visit(&node, world)?;
        let children: Vec<gltf::Node<'d>> = node.children().collect();
        stack.extend(children.into_iter().rev().map(|c| (c, world, depth + 1)));
    }
    Ok(())
}

impl Nodes<'_> {
    /// Adds the meshes and lights of `scene`'s nodes, depth first in document order;
    /// returns the first camera (and its aspect ratio) and the bounds of the meshes.
    fn add(&mut self, scene: &gltf::Scene<'_>) -> Result<(FirstCamera, Aabb), FormatError> {
        let path = self.path;
        walk_nodes(scene, path, |node, _| {
            if let Some(m) = node.mesh() {
                self.uses[m.index()] += 1;
            }
            Ok(())
        })?;
        let mut camera: FirstCamera = None;
        let mut bounds = Aabb::EMPTY;
        walk_nodes(scene, path, |node, world| {
            if let Some(mesh) = node.mesh() {
                self.place_mesh(&mesh, world, &mut bounds)?;
            }
            if let Some(c) = node.camera()
                && camera.is_none()
            {
                camera = Some(camera_of(&c, world, path)?);
            }
            if let Some(l) = node.light() {
                light(&l, world, &mut self.b, &mut self.warnings, path)?;
            }
            Ok(())
        })?;
        Ok((camera, bounds))
    }

    /// Places `mesh` under `world`: a mesh that several nodes place is read once, as an
    /// object in its own space, and each node becomes an instance of it (pbrt-v4 §7.1.4;
    /// `--flatten-instances` copies them instead); a mesh placed once, or under a singular
    /// transform (which an instance cannot invert), is copied into the world.
    fn place_mesh(
        &mut self,
        mesh: &gltf::Mesh<'_>,
        world: Mat4,
        bounds: &mut Aabb,
    ) -> Result<(), FormatError> {
        let path = self.path;
        let affine = glam::Affine3A::from_mat4(world);
        if self.uses[mesh.index()] < 2 || affine.matrix3.determinant() == 0.0 {
            for mut out in self.primitives(mesh)? {
                out.transform(&affine);
                *bounds = out.positions.iter().fold(*bounds, |a, p| a.including(*p));
                self.b.add_mesh(out).map_err(|e| bad(path, e.to_string()))?;
            }
            return Ok(());
        }
        let (object, object_box) = match self.objects[mesh.index()] {
            Some(o) => o,
            None => {
                let meshes = self.primitives(mesh)?;
                let object_box =
                    meshes.iter().flat_map(|m| m.positions.iter()).fold(Aabb::EMPTY, |a, p| a.including(*p));
                let id = self.b.add_prototype(meshes).map_err(|e| bad(path, e.to_string()))?;
                self.objects[mesh.index()] = Some((id, object_box));
                (id, object_box)
            }
        };
        if !object_box.is_empty() {
            let corners = (0..8).map(|k| {
                let pick = |bit: usize, axis: usize| {
                    if k & bit == 0 { object_box.min[axis] } else { object_box.max[axis] }
                };
                affine.transform_point3(Vec3::new(pick(1, 0), pick(2, 1), pick(4, 2)))
            });
            *bounds = bounds.union(Aabb::from_points(corners));
        }
        self.b.add_instance(object, affine).map_err(|e| bad(path, e.to_string()))
    }

    /// The triangle primitives of `mesh` as meshes in its own space (other modes warn).
    fn primitives(&mut self, mesh: &gltf::Mesh<'_>) -> Result<Vec<Mesh>, FormatError> {
        let path = self.path;
        let mut out = Vec::new();
        for prim in mesh.primitives() {
            if prim.mode() != gltf::mesh::Mode::Triangles {
                self.warnings.push(format!(
                    "{}: mesh {}: primitives of mode {:?} are not supported; skipped",
                    path.display(),
                    mesh.index(),
                    prim.mode()
                ));
                continue;
            }
            let m = prim.material().index().map_or(self.default, |i| self.materials[i]);
            let uv_map = texcoord::UvMap::of(&prim.material());
            let second = texcoord::UvMap::second_set(&prim.material());
            let mesh_of_prim = primitive(&prim, self.buffers, m, &uv_map, second, path)?;
            if let Some(set) =
                second.filter(|_| mesh_of_prim.uvs1.is_empty() && !mesh_of_prim.positions.is_empty())
            {
                let message = format!(
                    "{}: mesh {}: a primitive has no TEXCOORD_{set}, which material \"{}\" reads; it reads TEXCOORD_{} there",
                    path.display(),
                    mesh.index(),
                    material_name(&prim.material()),
                    uv_map.set
                );
                // Once per mesh and material, not once per primitive.
                if !self.warnings.0.contains(&message) {
                    self.warnings.push(message);
                }
            }
            out.push(mesh_of_prim);
        }
        Ok(out)
    }
}

/// A texture image as linear RGB (the base colour is sRGB-encoded in glTF).
fn image_of(data: &gltf::image::Data) -> Option<Arc<Image>> {
    decode(data, true)
}

/// A texture image's RGB in [0, 1] (8- and 16-bit channels over their largest value),
/// sRGB-decoded if `srgb` (colours), else as it is (data: normal textures, whose 16 bits
/// are kept); floats are linear already and kept as they are; grey images in every
/// channel.
fn decode(data: &gltf::image::Data, srgb: bool) -> Option<Arc<Image>> {
    let (k, values) = channels(data)?;
    let srgb = srgb
        && !matches!(
            data.format,
            gltf::image::Format::R32G32B32FLOAT | gltf::image::Format::R32G32B32A32FLOAT
        );
    let texels = values
        .chunks_exact(k)
        .map(|c| if k >= 3 { Vec3::new(c[0], c[1], c[2]) } else { Vec3::splat(c[0]) })
        .map(|c| if srgb { c.map(srgb_to_linear) } else { c })
        .collect();
    Image::new(data.width, data.height, texels).map(Arc::new)
}

/// The alpha channel of a texture with one (linear: glTF's alpha is not sRGB-encoded), in
/// every channel; none for images without alpha.
fn alpha_of(data: &gltf::image::Data) -> Option<Arc<Image>> {
    let (k, values) = channels(data)?;
    if k != 2 && k != 4 {
        return None;
    }
    let texels = values.chunks_exact(k).map(|c| Vec3::splat(c[k - 1])).collect();
    Image::new(data.width, data.height, texels).map(Arc::new)
}

/// The channels per texel of a decoded image and its width × height texels' channel
/// values: 8- and 16-bit integers (the `gltf` crate's bytes of the `image` crate's
/// buffers, native-endian) over 255 and 65535, 32-bit floats as they are (0 where not
/// finite). `None` for a
/// format it does not name or fewer bytes than the size asks for.
fn channels(data: &gltf::image::Data) -> Option<(usize, Vec<f32>)> {
    use gltf::image::Format;
    let (k, bytes) = match data.format {
        Format::R8 => (1, 1),
        Format::R8G8 => (2, 1),
        Format::R8G8B8 => (3, 1),
        Format::R8G8B8A8 => (4, 1),
        Format::R16 => (1, 2),
        Format::R16G16 => (2, 2),
        Format::R16G16B16 => (3, 2),
        Format::R16G16B16A16 => (4, 2),
        Format::R32G32B32FLOAT => (3, 4),
        Format::R32G32B32A32FLOAT => (4, 4),
    };
    let n = (data.width as usize).checked_mul(data.height as usize)?.checked_mul(k)?;
    let px = data.pixels.get(..n.checked_mul(bytes)?)?;
    let values = match bytes {
        1 => px.iter().map(|&c| f32::from(c) / 255.0).collect(),
        2 => px.chunks_exact(2).map(|c| f32::from(u16::from_ne_bytes([c[0], c[1]])) / 65535.0).collect(),
        _ => px
            .chunks_exact(4)
            .map(|c| f32::from_ne_bytes([c[0], c[1], c[2], c[3]]))
            .map(|x| if x.is_finite() { x } else { 0.0 })
            .collect(),
    };
    Some((k, values))
}

/// `alphaMode` `MASK` as a cut-out: coverage = the base colour factor's alpha × the base
/// colour texture's alpha, a hole below `alphaCutoff` (default 0.5; glTF 2.0 spec, §3.9,
/// "Alpha Coverage"). `OPAQUE` and `BLEND` are opaque; `COLOR_0`'s alpha is not used.
fn alpha_mask(m: &gltf::Material<'_>, alphas: &[Option<Arc<Image>>]) -> Option<AlphaMask> {
    if m.alpha_mode() != gltf::material::AlphaMode::Mask {
        return None;
    }
    let pbr = m.pbr_metallic_roughness();
    let factor = finite_or(pbr.base_color_factor()[3], 1.0).clamp(0.0, 1.0);
    let alpha = match pbr
        .base_color_texture()
        .and_then(|t| alphas.get(t.texture().source().index()).cloned().flatten())
    {
        Some(image) => Texture::Image { image, tint: Vec3::splat(factor), scale: Vec2::ONE },
        None => Texture::Constant(Vec3::splat(factor)),
    };
    Some(AlphaMask { alpha, cutoff: finite_or(m.alpha_cutoff().unwrap_or(0.5), 0.5) })
}

/// glTF's metallic-roughness material as Whitted's (see `docs/gltf.md`): the base colour
/// (factor × texture) is the diffuse texture, and the renderer's metallic-roughness model
/// (`whitted_render::MetalRough`: F₀ = lerp(0.04, base colour, metallic), glTF 2.0 spec,
/// Appendix B) derives the diffuse, highlight and mirror colours from it at each point.
/// A transmissive material (`KHR_materials_transmission`) is a dielectric instead.
fn material(
    m: &gltf::Material<'_>,
    textures: &[Option<Arc<Image>>],
    warnings: &mut Warnings,
    path: &Path,
) -> Material {
    let pbr = m.pbr_metallic_roughness();
    let [r, g, bl, _] = pbr.base_color_factor();
    let base = Vec3::new(r, g, bl);
    let mr = MetalRough {
        metallic: finite_or(pbr.metallic_factor(), 1.0).clamp(0.0, 1.0),
        roughness: finite_or(pbr.roughness_factor(), 1.0).clamp(0.0, 1.0),
    };
    let name = material_name(m);
    let diffuse = match pbr
        .base_color_texture()
        .and_then(|t| textures.get(t.texture().source().index()).cloned().flatten())
    {
        Some(image) => Texture::Image { image, tint: base, scale: Vec2::ONE },
        None => Texture::Constant(base),
    };
    if pbr.metallic_roughness_texture().is_some() || m.occlusion_texture().is_some() {
        warnings.push(format!(
            "{}: material \"{name}\": metallic-roughness and occlusion textures are not used",
            path.display()
        ));
    }
    let [er, eg, eb] = m.emissive_factor();
    let emission = Vec3::new(er, eg, eb) * m.emissive_strength().unwrap_or(1.0);
    let emission_map = emission_map(m, emission, textures, warnings, path);
    let transmission = m.transmission().map_or(0.0, |t| t.transmission_factor().clamp(0.0, 1.0));
    if transmission > 0.0 {
        let ior = m.ior().unwrap_or(1.5).max(1.0);
        return Material {
            name,
            ambient: Vec3::splat(1.0 - transmission),
            diffuse: Texture::Constant(base * (1.0 - mr.metallic) * (1.0 - transmission)),
            specular: Vec3::ONE,
            exponent: mr.phong_exponent(),
            mirror: Vec3::ZERO,
            mirror_fresnel: MirrorFresnel::None,
            dielectric: Some(Dielectric { ior, transmit: base * transmission, absorption: Vec3::ZERO }),
            emission,
            emission_map,
            emission_two_sided: false,
            metal_rough: None,
            alpha_mask: None,
            mix: None,
            roughness: None,
            bump: None,
            normal_map: None,
        };
    }
    Material {
        name,
        ambient: Vec3::ONE,
        diffuse,
        specular: Vec3::ZERO,
        exponent: mr.phong_exponent(),
        mirror: Vec3::ZERO,
        mirror_fresnel: MirrorFresnel::None,
        dielectric: None,
        emission,
        emission_map,
        emission_two_sided: false,
        metal_rough: Some(mr),
        alpha_mask: None,
        mix: None,
        roughness: None,
        bump: None,
        normal_map: None,
    }
}

/// `emissiveTexture` (glTF 2.0 spec, §3.9.2: emission = emissiveFactor × the texture's
/// sRGB-decoded colour, × `KHR_materials_emissive_strength`), read through its own
/// `KHR_texture_transform` at the coordinates the primitives hold (the base colour
/// texture's, see `texcoord.rs`), or on another `TEXCOORD_n` at the second set they then
/// hold too (`Mesh::uvs1`; a primitive without that set reads its first). One whose image
/// cannot be decoded leaves the factor alone, with a warning. `None` without a texture
/// or with a black factor (nothing to emit).
fn emission_map(
    m: &gltf::Material<'_>,
    emission: Vec3,
    textures: &[Option<Arc<Image>>],
    warnings: &mut Warnings,
    path: &Path,
) -> Option<EmissionMap> {
    let info = m.emissive_texture()?;
    if emission == Vec3::ZERO {
        return None;
    }
    let what = "the emissive texture's image cannot be decoded; the emissive factor alone is used";
    let image = decoded(textures, info.texture().source().index(), m, what, warnings, path)?;
    // On another set than the primitives' own, the texture reads the second set they then
    // hold (`Mesh::uvs1`): the decision the primitives' reader takes (`UvMap::second_set`,
    // which gives an emissive texture's set the first claim on it).
    let own = texcoord::UvMap::of_info(&info);
    let (from, second_set) = texcoord::UvMap::source(m, own.set).unwrap_or((texcoord::UvMap::of(m), false));
    Some(EmissionMap {
        texture: Texture::Image { image, tint: emission, scale: Vec2::ONE },
        uv_from_surface: own.relative_to(&from),
        second_set,
    })
}

/// `normalTexture` as a tangent-space normal map (glTF 2.0 spec, §3.9.3): its linear
/// image, `scale` on x and y, and its coordinates through its own `KHR_texture_transform`:
/// from those the primitives read (the base colour texture's, see `texcoord.rs`), or on
/// another `TEXCOORD_n` from the second set they then hold (`Mesh::uvs1`, as for an
/// emissive texture). The primitives hold two sets at most: with the emissive texture on
/// a third, the normal texture reads the base colour's set, with a warning.
fn normal_map(
    m: &gltf::Material<'_>,
    images: &[Option<Arc<Image>>],
    warnings: &mut Warnings,
    path: &Path,
) -> Option<NormalMap> {
    let n = m.normal_texture()?;
    let what = "the normal texture's image cannot be decoded; not applied";
    let image = decoded(images, n.texture().source().index(), m, what, warnings, path)?;
    let name = material_name(m);
    let own = texcoord::UvMap::of_normal(&n);
    // On another set than the primitives' own, the second set they hold, as for the
    // emission (`emission_map`); on a third, theirs.
    let source = texcoord::UvMap::source(m, own.set);
    let mesh = texcoord::UvMap::of(m);
    if source.is_none() {
        warnings.push(format!(
            "{}: material \"{name}\": the normal texture's TEXCOORD_{} is not read; it uses the base colour's TEXCOORD_{}",
            path.display(),
            own.set,
            mesh.set
        ));
    }
    let (from, second_set) = source.unwrap_or((mesh, false));
    Some(NormalMap {
        image,
        scale: finite_or(n.scale(), 1.0),
        uv_from_surface: own.relative_to(&from),
        bitangent: Bitangent::Handed,
        second_set,
    })
}

/// Image `index` of `images` (those that decoded), or `None` with the warning `what`
/// about material `m`.
fn decoded(
    images: &[Option<Arc<Image>>],
    index: usize,
    m: &gltf::Material<'_>,
    what: &str,
    warnings: &mut Warnings,
    path: &Path,
) -> Option<Arc<Image>> {
    let image = images.get(index).cloned().flatten();
    if image.is_none() {
        warnings.push(format!("{}: material \"{}\": {what}", path.display(), material_name(m)));
    }
    image
}

/// The material's name for messages: its own, else its index.
fn material_name(m: &gltf::Material<'_>) -> String {
    m.name().map_or_else(|| format!("glTF material {}", m.index().unwrap_or(0)), str::to_owned)
}

/// `x`, or `default` if it is not finite.
fn finite_or(x: f32, default: f32) -> f32 {
    if x.is_finite() { x } else { default }
}

/// One triangle primitive as a mesh: positions, normals, the uv set its base colour
/// texture reads through `uv_map` (its transform, then v flipped: glTF's v runs down the
/// image, whitted's up) and colours, with every index checked.
fn primitive(
    p: &gltf::Primitive<'_>,
    buffers: &[gltf::buffer::Data],
    material: MaterialId,
    uv_map: &texcoord::UvMap,
    second: Option<u32>,
    path: &Path,
) -> Result<Mesh, FormatError> {
    let reader = p.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
    for (_, a) in p.attributes() {
        if a.count() > MAX_ELEMENTS {
            return Err(bad(path, format!("an accessor of {} elements is larger than supported", a.count())));
        }
    }
    let positions: Vec<Vec3> = reader
        .read_positions()
        .ok_or_else(|| bad(path, "a primitive has no POSITION"))?
        .map(Vec3::from)
        .collect();
    let n = positions.len();
    let normals: Vec<Vec3> = reader.read_normals().map(|it| it.map(Vec3::from).collect()).unwrap_or_default();
    let uvs: Vec<Vec2> = reader
        .read_tex_coords(uv_map.set)
        .map(|t| t.into_f32().map(|uv| uv_map.apply(uv)).collect())
        .unwrap_or_default();
    // The second set a texture reads (`texcoord::UvMap::second_set`), as glTF has it but
    // with v flipped (the texture's own transform applies when it is read).
    let uvs1: Vec<Vec2> = second
        .and_then(|set| reader.read_tex_coords(set))
        .map(|t| {
            let identity = texcoord::UvMap::identity(second.unwrap_or(0));
            t.into_f32().map(|uv| identity.apply(uv)).collect()
        })
        .unwrap_or_default();
    // TANGENT: xyz a unit tangent, w = ±1 the bitangent's sign (glTF 2.0 spec, §3.7.2.1);
    // kept only where a normal texture uses them.
    let tangents: Vec<Vec4> = match reader.read_tangents() {
        Some(t) if p.material().normal_texture().is_some() => t.map(Vec4::from).collect(),
        _ => Vec::new(),
    };
    // COLOR_0 multiplies the base colour (glTF 2.0 spec, §3.7.2 and §3.9.2); alpha is not used.
    let colours: Vec<Vec3> =
        reader.read_colors(0).map(|c| c.into_rgb_f32().map(Vec3::from).collect()).unwrap_or_default();
    if [normals.len(), uvs.len(), uvs1.len(), colours.len(), tangents.len()].iter().any(|&k| k != 0 && k != n)
    {
        return Err(bad(
            path,
            format!(
                "a primitive's NORMAL, TEXCOORD_{}, COLOR_0 or TANGENT count differs from its POSITION count",
                uv_map.set
            ),
        ));
    }
    let flat: Vec<u32> = match reader.read_indices() {
        Some(i) => i.into_u32().collect(),
        None => (0..n as u32).collect(),
    };
    if !flat.len().is_multiple_of(3) {
        return Err(bad(path, format!("{} indices is not a multiple of 3", flat.len())));
    }
    if let Some(&i) = flat.iter().find(|&&i| i as usize >= n) {
        return Err(bad(path, format!("index {i} is out of range (the primitive has {n} vertices)")));
    }
    let indices = flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let mut mesh =
        Mesh { positions, normals, uvs, uvs1, colours, tangents, indices, materials: vec![material] };
    if mesh.normals.is_empty() {
        mesh.compute_vertex_normals();
    }
    Ok(mesh)
}

/// A glTF camera looks down its node's −z with +y up and +x right (glTF 2.0 spec, §3.10).
/// Returns the camera and the aspect ratio it asks for.
fn camera_of(c: &gltf::Camera<'_>, world: Mat4, path: &Path) -> Result<(Camera, Option<f32>), FormatError> {
    let eye = world.transform_point3(Vec3::ZERO);
    let forward = world.transform_vector3(Vec3::NEG_Z);
    let right = world.transform_vector3(Vec3::X);
    let up = world.transform_vector3(Vec3::Y);
    let (projection, aspect) = match c.projection() {
        gltf::camera::Projection::Perspective(p) => {
            let aspect = p.aspect_ratio();
            let yfov = p.yfov();
            // whitted's field of view is on the shorter image axis.
            let fov = match aspect {
                Some(a) if a < 1.0 => 2.0 * ((0.5 * yfov).tan() * a).atan(),
                _ => yfov,
            };
            (Projection::Perspective { fov_degrees: fov.to_degrees().clamp(1e-3, 179.0) }, aspect)
        }
        gltf::camera::Projection::Orthographic(o) => {
            let (x, y) = (o.xmag().abs(), o.ymag().abs());
            (Projection::Orthographic { size: 2.0 * x.min(y).max(1e-6) }, (y > 0.0).then(|| x / y))
        }
    };
    let cam =
        Camera::from_frame(eye, forward, right, up, projection).map_err(|e| bad(path, e.to_string()))?;
    Ok((cam, aspect))
}

/// `KHR_lights_punctual`: intensities carry over as they are (candela for point and spot
/// lights → intensity, lux for directional lights → irradiance); `range` is not used.
fn light(
    l: &gltf::khr_lights_punctual::Light<'_>,
    world: Mat4,
    b: &mut SceneBuilder,
    warnings: &mut Warnings,
    path: &Path,
) -> Result<(), FormatError> {
    use gltf::khr_lights_punctual::Kind;
    let colour = Vec3::from(l.color()) * l.intensity();
    let position = world.transform_point3(Vec3::ZERO);
    let direction = world
        .transform_vector3(Vec3::NEG_Z)
        .try_normalize()
        .ok_or_else(|| bad(path, "a light's node transform is degenerate"))?;
    if l.range().is_some() {
        warnings.push(format!(
            "{}: light range is not used (lights fall off with the inverse square)",
            path.display()
        ));
    }
    let light = match l.kind() {
        Kind::Point => Light::Point { position, intensity: colour },
        Kind::Directional => Light::Directional { direction, irradiance: colour },
        Kind::Spot { inner_cone_angle, outer_cone_angle } => {
            let outer = outer_cone_angle.clamp(0.0, std::f32::consts::FRAC_PI_2);
            let inner = inner_cone_angle.clamp(0.0, outer);
            Light::Spot {
                position,
                direction,
                intensity: colour,
                cos_cone: outer.cos(),
                cos_falloff_start: inner.cos(),
            }
        }
    };
    b.add_light(light).map_err(|e| bad(path, e.to_string()))
}
