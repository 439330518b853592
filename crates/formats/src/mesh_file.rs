//! Mesh files (OBJ with MTL materials, PLY; `.gz` accepted) into scene meshes.

use crate::error::{FormatError, Warnings};
use crate::image_io::read_texture;
use crate::io::{format_extension, read_text};
use crate::obj::{MtlMaterial, parse_mtl, parse_obj};
use crate::ply::read_ply;
use glam::{Vec2, Vec3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use whitted_render::{Dielectric, Image, Material, MaterialId, Mesh, SceneBuilder, Texture};

/// Image textures already read, by path, so a scene reads each file once.
#[derive(Debug, Default)]
pub struct TextureCache(HashMap<(PathBuf, bool), Arc<Image>>);

impl TextureCache {
    /// The texture at `path`, read on first use (sRGB-decoded, [`read_texture`]).
    ///
    /// # Errors
    /// The image cannot be read or decoded.
    pub fn get(&mut self, path: &Path) -> Result<Arc<Image>, FormatError> {
        self.get_encoded(path, true)
    }

    /// The data image (a normal map) at `path`, read on first use without sRGB decoding
    /// ([`crate::image_io::read_linear_texture`]).
    ///
    /// # Errors
    /// The image cannot be read or decoded.
    pub fn get_linear(&mut self, path: &Path) -> Result<Arc<Image>, FormatError> {
        self.get_encoded(path, false)
    }

    fn get_encoded(&mut self, path: &Path, srgb: bool) -> Result<Arc<Image>, FormatError> {
        let key = (path.to_path_buf(), srgb);
        if let Some(img) = self.0.get(&key) {
            return Ok(img.clone());
        }
        let read = if srgb { read_texture } else { crate::image_io::read_linear_texture };
        let img = Arc::new(read(path)?);
        self.0.insert(key, img.clone());
        Ok(img)
    }
}

fn check_format(path: &Path) -> Result<String, FormatError> {
    match format_extension(path).as_deref() {
        Some(ext @ ("obj" | "ply")) => Ok(ext.to_owned()),
        _ => Err(FormatError::invalid(path, "unknown mesh format (expected .obj or .ply, optionally .gz)")),
    }
}

/// Reads the triangles of an OBJ or PLY file, in the file's face order (polygons fanned in
/// place), as a mesh without materials (the file's are ignored).
///
/// # Errors
/// The file cannot be read or is malformed.
pub fn read_mesh_geometry(path: &Path) -> Result<Mesh, FormatError> {
    if check_format(path)? == "obj" { Ok(parse_obj(path, &read_text(path)?)?.mesh) } else { read_ply(path) }
}

/// Whitted's material for an MTL entry: `Kd` (or `map_Kd` tinted by `Kd`) is the diffuse
/// colour, `Ks` and `Ns` the highlight, `Ke` the emission; `illum` 3 and 5 make `Ks` a
/// mirror reflectance, `illum` 4, 6 and 7 (or `d` < 1 with `Ni` > 1) a dielectric of index
/// `Ni` tinted by `Tf`.
fn material_from_mtl(
    m: &MtlMaterial,
    mtl_path: &Path,
    textures: &mut TextureCache,
) -> Result<Material, FormatError> {
    let kd = m.diffuse.unwrap_or(Vec3::splat(0.8));
    let ks = m.specular.unwrap_or(Vec3::ZERO);
    let diffuse = match &m.diffuse_map {
        Some(file) => Texture::Image {
            image: textures.get(&mtl_path.parent().unwrap_or(Path::new("")).join(file)).map_err(|e| {
                FormatError::invalid(
                    mtl_path,
                    format!("material \"{}\": cannot read the map_Kd texture: {e}", m.name),
                )
            })?,
            tint: m.diffuse.unwrap_or(Vec3::ONE),
            scale: Vec2::ONE,
        },
        None => Texture::Constant(kd),
    };
    let illum = m.illum.unwrap_or(2);
    let transparent =
        matches!(illum, 4 | 6 | 7) || (m.dissolve.is_some_and(|d| d < 1.0) && m.ior.is_some_and(|n| n > 1.0));
    let mut mat = Material {
        name: m.name.clone(),
        diffuse,
        specular: ks,
        exponent: m.shininess.unwrap_or(10.0).max(0.0),
        emission: m.emission.unwrap_or(Vec3::ZERO),
        ..Material::default()
    };
    if matches!(illum, 3 | 5) {
        mat.mirror = ks;
    }
    if transparent {
        mat.dielectric = Some(Dielectric {
            ior: m.ior.filter(|&n| n > 0.0).unwrap_or(1.5),
            transmit: m.transmission_filter.unwrap_or(Vec3::ONE),
            absorption: Vec3::ZERO,
        });
    }
    Ok(mat)
}

/// Reads a mesh file into a scene mesh. With `material`, every triangle gets it and any
/// MTL file is not read; otherwise the OBJ's `usemtl` materials are read from its
/// `mtllib` files (relative to the OBJ; their `map_Kd` images relative to the MTL file)
/// and added to `builder`. Triangles without a material, or whose `usemtl` names a
/// material no library defines (a warning), get `fallback`.
///
/// # Errors
/// The file, a material library or a texture cannot be read or is malformed.
pub fn load_mesh(
    path: &Path,
    material: Option<MaterialId>,
    fallback: MaterialId,
    builder: &mut SceneBuilder,
    textures: &mut TextureCache,
    warnings: &mut Warnings,
) -> Result<Mesh, FormatError> {
    if check_format(path)? == "ply" {
        return Ok(Mesh { materials: vec![material.unwrap_or(fallback)], ..read_ply(path)? });
    }
    let obj = parse_obj(path, &read_text(path)?)?;
    let materials = match material {
        Some(m) => vec![m],
        None if obj.material_names.is_empty() => vec![fallback],
        None => {
            let dir = path.parent().unwrap_or(Path::new(""));
            // Each material with the MTL file that defines it (the first definition wins).
            let mut library: HashMap<String, (MtlMaterial, PathBuf)> = HashMap::new();
            for (file, location) in &obj.material_libraries {
                let mtl_path = dir.join(file);
                let text = read_text(&mtl_path).map_err(|e| {
                    FormatError::at(
                        location.clone(),
                        format!("cannot read material library \"{}\": {e}", mtl_path.display()),
                    )
                })?;
                for m in parse_mtl(&mtl_path, &text)? {
                    library.entry(m.name.clone()).or_insert_with(|| (m, mtl_path.clone()));
                }
            }
            let mut ids = Vec::with_capacity(obj.material_names.len());
            for name in &obj.material_names {
                match library.get(name) {
                    Some((m, mtl_path)) => {
                        ids.push(builder.add_material(material_from_mtl(m, mtl_path, textures)?))
                    }
                    None => {
                        warnings.push(format!(
                            "{}: material \"{name}\" is not defined by any mtllib; using the default material",
                            path.display()
                        ));
                        ids.push(fallback);
                    }
                }
            }
            obj.face_materials.iter().map(|m| m.map_or(fallback, |i| ids[i as usize])).collect()
        }
    };
    Ok(Mesh { materials, ..obj.mesh })
}
