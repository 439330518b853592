//! The TOML scene format (documented in `docs/scene-format.md`).
//!
//! The document is parsed once into spanned values; each table is then read into its
//! checked type, so every error, however deep, names file:line:col, the key, and what was
//! expected.

mod spec;
pub mod values;

use crate::error::{FormatError, Location, Warnings};
use crate::io::read_text;
use crate::loaded::LoadedScene;
use crate::mesh_file::{TextureCache, load_mesh};
use glam::{Affine3A, Vec3};
use serde::Deserialize;
use spec::*;
use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use toml::Spanned;
use toml::de::{DeTable, DeValue, ValueDeserializer};
use values::{Colour, Count, NonNegative, Num, Positive, Scale2, V3, compose};
use whitted_accel::AccelKind;
use whitted_geom::{Sphere, TriangleTest};
use whitted_render::{
    Bitangent, Camera, CheckerSpace, Dielectric, Filter, Light, Material, MaterialId, Mesh, MirrorFresnel,
    NormalMap, Projection, SceneBuilder, SceneError, Texture,
};

/// Reads the scene file at `path`.
///
/// # Errors
/// The file cannot be read, or anything in it (or in a mesh it names) is wrong.
pub fn load_scene(path: &Path) -> Result<LoadedScene, FormatError> {
    let text = read_text(path)?;
    parse_scene(&text, path)
}

/// Reads scene `text`; `path` names it in messages and relative paths resolve from its folder.
///
/// # Errors
/// Anything in the scene (or in a mesh it names) is wrong.
pub fn parse_scene(text: &str, path: &Path) -> Result<LoadedScene, FormatError> {
    let ctx = Ctx { path, text, dir: path.parent().map(Path::to_path_buf).unwrap_or_default() };
    let root = DeTable::parse(text).map_err(|e| ctx.de_error(&e, ""))?;
    let mut root = root.into_inner();
    let mut take = |key: &str| {
        let k = root.keys().find(|k| k.get_ref() == key).cloned();
        k.and_then(|k| root.remove(&k))
    };
    let camera = take("camera");
    let film = take("film");
    let render = take("render");
    let materials = take("materials");
    let lights = take("lights");
    let objects = take("objects");
    if let Some(k) = root.keys().next() {
        return Err(ctx.error(
            k.span(),
            format!(
                "unknown key `{}` (expected camera, film, render, materials, lights or objects)",
                k.get_ref()
            ),
        ));
    }

    let mut loader = Loader {
        ctx: &ctx,
        builder: SceneBuilder::new(),
        materials: HashMap::new(),
        default_material: None,
        textures: TextureCache::default(),
        warnings: Warnings::default(),
    };
    let mut output = None;
    let mut exposure = 0.0;
    if let Some(v) = film {
        let span = v.span();
        let f: FilmSpec = ctx.read(v, "film")?;
        output = f.output.as_ref().map(PathBuf::from);
        exposure = f.exposure.map_or(0.0, |e| e.0);
        loader.film(f, span)?;
    }
    if let Some(v) = render {
        let r: RenderSpec = ctx.read(v, "render")?;
        loader.render_settings(r)?;
    }
    if let Some(v) = camera {
        let span = v.span();
        let c: CameraSpec = ctx.read(v, "camera")?;
        loader.camera(c, span)?;
    }
    if let Some(v) = materials {
        let span = v.span();
        let DeValue::Table(table) = v.into_inner() else {
            return Err(ctx.error(span, "materials: expected a table of named materials"));
        };
        for (name, value) in table {
            let context = format!("materials.{}", name.get_ref());
            let m_span = value.span();
            let m: MaterialSpec = ctx.read(value, &context)?;
            let material = loader.material(name.get_ref(), m, &context, m_span.clone())?;
            material.validate().map_err(|e| ctx.error(m_span.clone(), e.to_string()))?;
            let id = loader.builder.add_material(material);
            loader.materials.insert(name.get_ref().to_string(), id);
        }
    }
    for (i, v) in array(&ctx, objects, "objects")?.into_iter().enumerate() {
        loader.object(v, i)?;
    }
    for (i, v) in array(&ctx, lights, "lights")?.into_iter().enumerate() {
        loader.light(v, i)?;
    }
    Ok(LoadedScene {
        builder: loader.builder,
        output,
        exposure,
        warnings: loader.warnings,
        default_lighting: None,
        inputs: Vec::new(),
    })
}

fn array<'i>(
    ctx: &Ctx<'_>,
    v: Option<Spanned<DeValue<'i>>>,
    what: &str,
) -> Result<Vec<Spanned<DeValue<'i>>>, FormatError> {
    let Some(v) = v else { return Ok(Vec::new()) };
    let span = v.span();
    match v.into_inner() {
        DeValue::Array(a) => Ok(a.into_iter().collect()),
        _ => Err(ctx.error(span, format!("{what}: expected an array of tables ([[{what}]])"))),
    }
}

struct Ctx<'a> {
    path: &'a Path,
    text: &'a str,
    dir: PathBuf,
}

/// serde's "invalid type: X, expected Y" read as "expected Y, found X".
fn rephrase(message: &str) -> String {
    for prefix in ["invalid type: ", "invalid value: "] {
        if let Some(rest) = message.strip_prefix(prefix)
            && let Some((found, expected)) = rest.split_once(", expected ")
        {
            return format!("expected {expected}, found {found}");
        }
    }
    if let Some(rest) = message.strip_prefix("unknown field ") {
        return match rest.split_once(", expected ") {
            Some((key, options)) => format!("unknown key {key} (expected {options})"),
            None => format!("unknown key {rest}"),
        };
    }
    if let Some(rest) = message.strip_prefix("missing field ") {
        return format!("missing key {rest}");
    }
    message.to_owned()
}

impl Ctx<'_> {
    fn location(&self, span: Range<usize>) -> Location {
        Location::from_offset(self.path, self.text, span.start)
    }

    fn error(&self, span: Range<usize>, message: impl Into<String>) -> FormatError {
        FormatError::at(self.location(span), message)
    }

    fn de_error(&self, e: &toml::de::Error, context: &str) -> FormatError {
        // The key path is only in the error's display without input: "message\nin `a.b`".
        let mut plain = e.clone();
        plain.set_input(None);
        let shown = plain.to_string();
        let keys = shown.lines().rev().find_map(|l| l.strip_prefix("in `").and_then(|l| l.strip_suffix('`')));
        let path = match (context.is_empty(), keys) {
            (true, None) => String::new(),
            (true, Some(k)) => format!("{k}: "),
            (false, None) => format!("{context}: "),
            (false, Some(k)) => format!("{context}.{k}: "),
        };
        let message = format!("{path}{}", rephrase(e.message().trim()));
        match e.span() {
            Some(span) => self.error(span, message),
            None => FormatError::invalid(self.path, message),
        }
    }

    fn read<'i, T: Deserialize<'i>>(&self, v: Spanned<DeValue<'i>>, context: &str) -> Result<T, FormatError> {
        T::deserialize(ValueDeserializer::from(v)).map_err(|e| self.de_error(&e, context))
    }

    fn resolve(&self, file: &str) -> PathBuf {
        self.dir.join(file)
    }
}

struct Loader<'a> {
    ctx: &'a Ctx<'a>,
    builder: SceneBuilder,
    materials: HashMap<String, MaterialId>,
    default_material: Option<MaterialId>,
    textures: TextureCache,
    warnings: Warnings,
}

fn scene_error(ctx: &Ctx<'_>, span: Range<usize>, context: &str, e: &SceneError) -> FormatError {
    ctx.error(span, format!("{context}: {e}"))
}

impl Loader<'_> {
    fn film(&mut self, f: FilmSpec, span: Range<usize>) -> Result<(), FormatError> {
        let film = &mut self.builder.film;
        if let Some(Count(w)) = f.width {
            film.width = w;
        }
        if let Some(Count(h)) = f.height {
            film.height = h;
        }
        if let Some(Count(s)) = f.samples {
            film.samples_per_pixel = s;
        }
        film.filter = match f.filter {
            None => Filter::default(),
            Some(FilterSpec::Box { radius }) => Filter::Box { radius },
            Some(FilterSpec::Gaussian { radius, sigma }) => Filter::Gaussian { radius, sigma },
        };
        film.validate().map_err(|e| self.ctx.error(span, e.to_string()))
    }

    fn render_settings(&mut self, r: RenderSpec) -> Result<(), FormatError> {
        let s = &mut self.builder.settings;
        if let Some(d) = r.max_depth {
            let limit = whitted_render::scene::MAX_DEPTH_LIMIT;
            if *d.get_ref() > limit {
                return Err(self.ctx.error(
                    d.span(),
                    format!("render.max_depth: at most {limit} is allowed, got {}", d.get_ref()),
                ));
            }
            s.max_depth = *d.get_ref();
        }
        if let Some(NonNegative(t)) = r.min_throughput {
            s.min_throughput = t;
        }
        if let Some(Colour(c)) = r.background {
            s.background = c;
        }
        if let Some(Colour(c)) = r.ambient {
            s.ambient = c;
        }
        if let Some(a) = r.accelerator {
            s.accel = a
                .get_ref()
                .parse::<AccelKind>()
                .map_err(|e| self.ctx.error(a.span(), format!("render.accelerator: {e}")))?;
        }
        if let Some(t) = r.triangle_test {
            s.triangle_test = t
                .get_ref()
                .parse::<TriangleTest>()
                .map_err(|e| self.ctx.error(t.span(), format!("render.triangle_test: {e}")))?;
        }
        if let Some(seed) = r.seed {
            s.seed = seed;
        }
        Ok(())
    }

    fn camera(&mut self, c: CameraSpec, span: Range<usize>) -> Result<(), FormatError> {
        let kind = c.projection.as_ref().map_or("perspective", |p| p.get_ref().as_str());
        let projection = match kind {
            "perspective" => {
                if c.size.is_some() {
                    return Err(self
                        .ctx
                        .error(span, "camera: `size` is for orthographic cameras; use `fov`"));
                }
                Projection::Perspective { fov_degrees: c.fov.map_or(45.0, |f| f.0) }
            }
            "orthographic" => {
                if c.fov.is_some() {
                    return Err(self.ctx.error(span, "camera: `fov` is for perspective cameras; use `size`"));
                }
                Projection::Orthographic { size: c.size.map_or(2.0, |s| s.0) }
            }
            other => {
                let at = c.projection.as_ref().map_or(span.clone(), |p| p.span());
                return Err(self.ctx.error(
                    at,
                    format!(
                        "camera.projection: expected \"perspective\" or \"orthographic\", found \"{other}\""
                    ),
                ));
            }
        };
        let up = c.up.map_or(Vec3::Y, |u| u.0);
        let mut camera = Camera::new(c.eye.0, c.look_at.0, up, projection)
            .map_err(|e| self.ctx.error(span.clone(), e.to_string()))?;
        if c.focus_distance.is_some() && c.aperture.is_none() {
            return Err(self
                .ctx
                .error(span, "camera: `focus_distance` needs an `aperture` (the lens radius)"));
        }
        if let Some(NonNegative(radius)) = c.aperture {
            // In focus by default where the camera looks: at `look_at`.
            let focus = c.focus_distance.map_or_else(|| (c.look_at.0 - c.eye.0).length(), |f| f.0);
            camera = camera.with_lens(radius, focus).map_err(|e| self.ctx.error(span, e.to_string()))?;
        }
        self.builder.set_camera(camera);
        Ok(())
    }

    fn texture(&mut self, t: TextureSpec, context: &str) -> Result<Texture, FormatError> {
        let t = match t {
            TextureSpec::Constant(Colour(c)) => return Ok(Texture::Constant(c)),
            TextureSpec::Table(t) => t,
        };
        let span = t.kind.span();
        let ctx = self.ctx;
        let forbid = |present: bool, key: &str, kind: &str| {
            if present {
                Err(ctx.error(span.clone(), format!("{context}: a {kind} texture has no `{key}`")))
            } else {
                Ok(())
            }
        };
        match t.kind.get_ref().as_str() {
            "checker" => {
                forbid(t.file.is_some(), "file", "checker")?;
                forbid(t.tint.is_some(), "tint", "checker")?;
                let space = match t.space.as_ref().map(|s| s.get_ref().as_str()) {
                    None | Some("uv") => CheckerSpace::Uv,
                    Some("world") => CheckerSpace::World,
                    Some(other) => {
                        let at = t.space.as_ref().map_or(span.clone(), |s| s.span());
                        return Err(ctx.error(
                            at,
                            format!("{context}.space: expected \"uv\" or \"world\", found \"{other}\""),
                        ));
                    }
                };
                let scale = match t.scale {
                    None => 1.0,
                    Some(Scale2(s)) if s.x == s.y => s.x,
                    Some(_) => {
                        return Err(ctx.error(span, format!("{context}: a checker's scale is one number")));
                    }
                };
                Ok(Texture::Checker {
                    even: t.even.map_or(Vec3::ONE, |c| c.0),
                    odd: t.odd.map_or(Vec3::ZERO, |c| c.0),
                    scale,
                    space,
                })
            }
            "image" => {
                forbid(t.even.is_some() || t.odd.is_some(), "even/odd colour", "image")?;
                forbid(t.space.is_some(), "space", "image")?;
                let file = t.file.ok_or_else(|| {
                    ctx.error(span.clone(), format!("{context}: an image texture needs `file`"))
                })?;
                let path = ctx.resolve(file.get_ref());
                let image = self
                    .textures
                    .get(&path)
                    .map_err(|e| ctx.error(file.span(), format!("{context}.file: {e}")))?;
                Ok(Texture::Image {
                    image,
                    tint: t.tint.map_or(Vec3::ONE, |c| c.0),
                    scale: t.scale.map_or(glam::Vec2::ONE, |s| s.0),
                })
            }
            other => Err(ctx.error(
                span,
                format!("{context}.type: expected \"checker\" or \"image\", found \"{other}\""),
            )),
        }
    }

    fn material(
        &mut self,
        name: &str,
        m: MaterialSpec,
        context: &str,
        span: Range<usize>,
    ) -> Result<Material, FormatError> {
        let diffuse = match m.diffuse {
            Some(t) => self.texture(t, &format!("{context}.diffuse"))?,
            None => Texture::Constant(Vec3::ZERO),
        };
        // A bump map: heights along the shading normal; a constant has no slope.
        let bump = match m.bump {
            Some(t) => match self.texture(t, &format!("{context}.bump"))? {
                Texture::Constant(_) => None,
                t => Some(t),
            },
            None => None,
        };
        let normal_map = self.normal_map(m.normal_map, m.normal_map_scale, context, span.clone())?;
        if normal_map.is_some() && bump.is_some() {
            return Err(self.ctx.error(
                span,
                format!("{context}: `bump` and `normal_map` do not go together (a normal map replaces the shading normal)"),
            ));
        }
        let mirror_fresnel = match m.fresnel.as_ref().map(|f| f.get_ref().as_str()) {
            None | Some("none") => MirrorFresnel::None,
            Some("schlick") => MirrorFresnel::Schlick,
            Some(other) => {
                let at = m.fresnel.as_ref().map_or(0..0, |f| f.span());
                return Err(self.ctx.error(
                    at,
                    format!("{context}.fresnel: expected \"none\" or \"schlick\", found \"{other}\""),
                ));
            }
        };
        let dielectric = match m.ior {
            Some(Positive(_)) if m.mirror.is_some() || m.fresnel.is_some() => {
                return Err(self.ctx.error(
                    span,
                    format!("{context}: `mirror` and `fresnel` do not apply with `ior` (a transparent material reflects by its exact Fresnel term)"),
                ));
            }
            Some(Positive(ior)) => Some(Dielectric {
                ior,
                transmit: m.transmit.map_or(Vec3::ONE, |c| c.0),
                absorption: m.absorption.map_or(Vec3::ZERO, |c| c.0),
            }),
            None => {
                if m.transmit.is_some() || m.absorption.is_some() {
                    return Err(self.ctx.error(
                        span,
                        format!("{context}: `transmit` and `absorption` need `ior` (a transparent material)"),
                    ));
                }
                None
            }
        };
        Ok(Material {
            name: name.to_owned(),
            ambient: m.ambient.map_or(Vec3::ONE, |c| c.0),
            diffuse,
            specular: m.specular.map_or(Vec3::ZERO, |c| c.0),
            exponent: m.exponent.map_or(50.0, |e| e.0),
            mirror: m.mirror.map_or(Vec3::ZERO, |c| c.0),
            mirror_fresnel,
            dielectric,
            emission: m.emission.map_or(Vec3::ZERO, |c| c.0),
            emission_map: None,
            emission_two_sided: false,
            metal_rough: None,
            alpha_mask: None,
            mix: None,
            roughness: None,
            bump,
            normal_map,
        })
    }

    /// A material's `normal_map` (a file, relative to the scene's folder, read linear) and
    /// `normal_map_scale`: a tangent-space normal map with glTF's conventions (glTF 2.0
    /// spec, §3.9.3: +x the image's right, +y its top, `scale` multiplying x and y; the
    /// bitangent's sign MikkTSpace's, [`Bitangent::Handed`]).
    fn normal_map(
        &mut self,
        file: Option<Spanned<String>>,
        scale: Option<Num>,
        context: &str,
        span: Range<usize>,
    ) -> Result<Option<NormalMap>, FormatError> {
        let Some(file) = file else {
            return match scale {
                Some(_) => {
                    Err(self.ctx.error(span, format!("{context}: `normal_map_scale` needs `normal_map`")))
                }
                None => Ok(None),
            };
        };
        let path = self.ctx.resolve(file.get_ref());
        let image = self
            .textures
            .get_linear(&path)
            .map_err(|e| self.ctx.error(file.span(), format!("{context}.normal_map: {e}")))?;
        Ok(Some(NormalMap {
            image,
            scale: scale.map_or(1.0, |s| s.0),
            uv_from_surface: glam::Affine2::IDENTITY,
            bitangent: Bitangent::Handed,
            second_set: false,
        }))
    }

    fn material_ref(
        &mut self,
        m: &Option<Spanned<String>>,
        context: &str,
    ) -> Result<MaterialId, FormatError> {
        match m {
            Some(name) => self.materials.get(name.get_ref()).copied().ok_or_else(|| {
                let mut known: Vec<&str> = self.materials.keys().map(String::as_str).collect();
                known.sort_unstable();
                let known = if known.is_empty() {
                    "none are defined".to_owned()
                } else {
                    format!("defined: {}", known.join(", "))
                };
                self.ctx.error(
                    name.span(),
                    format!("{context}.material: no material named \"{}\" ({known})", name.get_ref()),
                )
            }),
            None => Ok(self.default_material()),
        }
    }

    fn default_material(&mut self) -> MaterialId {
        if let Some(&id) = self.materials.get("default") {
            return id;
        }
        *self.default_material.get_or_insert_with(|| self.builder.add_material(Material::default()))
    }

    fn transform(
        &self,
        steps: &[values::TransformStep],
        span: Range<usize>,
        context: &str,
    ) -> Result<Affine3A, FormatError> {
        compose(steps).map_err(|e| self.ctx.error(span, format!("{context}.transform: {e}")))
    }

    fn object(&mut self, v: Spanned<DeValue<'_>>, i: usize) -> Result<(), FormatError> {
        let span = v.span();
        let kind = type_of(self.ctx, &v, "objects", i, &["sphere", "box", "quad", "mesh"])?;
        let context = format!("objects[{i}] ({kind})");
        let ctx = self.ctx;
        let add_mesh = |b: &mut SceneBuilder, m: Mesh| {
            b.add_mesh(m).map_err(|e| scene_error(ctx, span.clone(), &context, &e))
        };
        match kind.as_str() {
            "sphere" => {
                let s: SphereSpec = ctx.read(v, &context)?;
                let material = self.material_ref(&s.material, &context)?;
                let m = self.transform(&s.transform, span.clone(), &context)?;
                let centre = m.transform_point3(s.center.map_or(Vec3::ZERO, |c| c.0));
                let scale = similarity_scale(&m).ok_or_else(|| {
                    ctx.error(span.clone(), format!("{context}.transform: a sphere can only be scaled equally on all axes (use a mesh for an ellipsoid)"))
                })?;
                let radius = s.radius.map_or(1.0, |r| r.0) * scale;
                self.builder
                    .add_sphere(Sphere::new(centre, radius), material)
                    .map_err(|e| scene_error(ctx, span.clone(), &context, &e))
            }
            "box" => {
                let b: BoxSpec = ctx.read(v, &context)?;
                if !(b.min.0.cmplt(b.max.0).all()) {
                    return Err(ctx.error(
                        span,
                        format!(
                            "{context}: min must be smaller than max on every axis, got {} and {}",
                            b.min.0, b.max.0
                        ),
                    ));
                }
                let material = self.material_ref(&b.material, &context)?;
                let mut mesh = Mesh::cuboid(b.min.0, b.max.0, material);
                mesh.transform(&self.transform(&b.transform, span.clone(), &context)?);
                add_mesh(&mut self.builder, mesh)
            }
            "quad" => {
                let q: QuadSpec = ctx.read(v, &context)?;
                if q.edge_u.0.cross(q.edge_v.0) == Vec3::ZERO {
                    return Err(ctx.error(span, format!("{context}: edge_u and edge_v must span an area")));
                }
                let material = self.material_ref(&q.material, &context)?;
                let mut mesh = Mesh::quad(q.corner.0, q.edge_u.0, q.edge_v.0, material);
                mesh.transform(&self.transform(&q.transform, span.clone(), &context)?);
                add_mesh(&mut self.builder, mesh)
            }
            _ => {
                let m: MeshSpec = ctx.read(v, &context)?;
                let material = match &m.material {
                    Some(_) => Some(self.material_ref(&m.material, &context)?),
                    None => None,
                };
                let fallback = match material {
                    Some(id) => id,
                    None => self.default_material(),
                };
                let path = ctx.resolve(m.file.get_ref());
                let mut mesh = load_mesh(
                    &path,
                    material,
                    fallback,
                    &mut self.builder,
                    &mut self.textures,
                    &mut self.warnings,
                )
                .map_err(|e| match e {
                    FormatError::Io { .. } => {
                        ctx.error(m.file.span(), format!("{context}.file: cannot read mesh: {e}"))
                    }
                    other => other,
                })?;
                if m.smooth == Some(false) {
                    mesh.normals.clear();
                } else if mesh.normals.is_empty() {
                    mesh.compute_vertex_normals();
                }
                if mesh.indices.is_empty() {
                    self.warnings.push(format!(
                        "{}: {context}: {} has no triangles",
                        ctx.location(span.clone()),
                        path.display()
                    ));
                }
                mesh.transform(&self.transform(&m.transform, span.clone(), &context)?);
                add_mesh(&mut self.builder, mesh)
            }
        }
    }

    fn light(&mut self, v: Spanned<DeValue<'_>>, i: usize) -> Result<(), FormatError> {
        let span = v.span();
        let kind = type_of(self.ctx, &v, "lights", i, &["point", "directional", "spot", "rect", "sphere"])?;
        let context = format!("lights[{i}] ({kind})");
        let ctx = self.ctx;
        let (light, visible) = match kind.as_str() {
            "point" => {
                let p: PointSpec = ctx.read(v, &context)?;
                (Light::Point { position: p.position.0, intensity: p.intensity.0 }, false)
            }
            "directional" => {
                let d: DirectionalSpec = ctx.read(v, &context)?;
                let direction = d.direction.0.try_normalize().ok_or_else(|| {
                    ctx.error(span.clone(), format!("{context}.direction: must not be zero"))
                })?;
                (Light::Directional { direction, irradiance: d.irradiance.0 }, false)
            }
            "spot" => {
                let s: SpotSpec = ctx.read(v, &context)?;
                let axis = match (s.look_at, s.direction) {
                    (Some(V3(t)), None) => t - s.position.0,
                    (None, Some(V3(d))) => d,
                    _ => {
                        return Err(ctx.error(
                            span,
                            format!("{context}: give exactly one of `look_at` and `direction`"),
                        ));
                    }
                };
                let direction = axis.try_normalize().ok_or_else(|| {
                    ctx.error(span.clone(), format!("{context}: the spot's direction must not be zero"))
                })?;
                let cone = s.cone_angle.map_or(30.0, |a| a.0);
                let start = s.falloff_start.map_or((cone - 5.0).max(0.0), |a| a.0);
                if cone > 180.0 || start > cone {
                    return Err(ctx.error(
                        span,
                        format!(
                            "{context}: need falloff_start ≤ cone_angle ≤ 180 degrees, got {start} and {cone}"
                        ),
                    ));
                }
                let light = Light::Spot {
                    position: s.position.0,
                    direction,
                    intensity: s.intensity.0,
                    cos_cone: cone.to_radians().cos(),
                    cos_falloff_start: start.to_radians().cos(),
                };
                (light, false)
            }
            "rect" => {
                let r: RectLightSpec = ctx.read(v, &context)?;
                let m = self.transform(&r.transform, span.clone(), &context)?;
                let (mut edge_u, mut edge_v) =
                    (m.transform_vector3(r.edge_u.0), m.transform_vector3(r.edge_v.0));
                // A mirroring transform would flip edge_u × edge_v: swap the edges so the
                // light keeps emitting from the same side of its surface.
                if m.matrix3.determinant() < 0.0 {
                    std::mem::swap(&mut edge_u, &mut edge_v);
                }
                let light = Light::Rect {
                    corner: m.transform_point3(r.corner.0),
                    edge_u,
                    edge_v,
                    radiance: r.radiance.0,
                    samples: r.samples.map_or(16, |s| s.0),
                };
                (light, r.visible.unwrap_or(true))
            }
            _ => {
                let s: SphereLightSpec = ctx.read(v, &context)?;
                let m = self.transform(&s.transform, span.clone(), &context)?;
                let scale = similarity_scale(&m).ok_or_else(|| {
                    ctx.error(
                        span.clone(),
                        format!("{context}.transform: a sphere can only be scaled equally on all axes"),
                    )
                })?;
                let light = Light::Sphere {
                    sphere: Sphere::new(m.transform_point3(s.center.0), s.radius.0 * scale),
                    radiance: s.radiance.0,
                    samples: s.samples.map_or(16, |s| s.0),
                };
                (light, s.visible.unwrap_or(true))
            }
        };
        let added =
            if visible { self.builder.add_visible_area_light(light) } else { self.builder.add_light(light) };
        added.map_err(|e| scene_error(ctx, span, &context, &e))
    }
}

/// The `type` of an element of `objects` or `lights`, checked against `options`.
fn type_of(
    ctx: &Ctx<'_>,
    v: &Spanned<DeValue<'_>>,
    what: &str,
    i: usize,
    options: &[&str],
) -> Result<String, FormatError> {
    let span = v.span();
    let DeValue::Table(t) = v.get_ref() else {
        return Err(ctx.error(span, format!("{what}[{i}]: expected a table")));
    };
    let Some((_, kind)) = t.iter().find(|(k, _)| k.get_ref() == "type") else {
        return Err(
            ctx.error(span, format!("{what}[{i}]: missing key `type` (one of {})", options.join(", ")))
        );
    };
    match kind.get_ref().as_str() {
        Some(s) if options.contains(&s) => Ok(s.to_owned()),
        Some(s) => Err(ctx.error(
            kind.span(),
            format!("{what}[{i}].type: expected one of {}, found \"{s}\"", options.join(", ")),
        )),
        None => Err(ctx.error(kind.span(), format!("{what}[{i}].type: expected a string"))),
    }
}

/// The uniform scale factor of a similarity transform (rotation, reflection, uniform
/// scale, translation), or `None` when it stretches unequally or shears.
fn similarity_scale(m: &Affine3A) -> Option<f32> {
    let cols = [m.matrix3.x_axis, m.matrix3.y_axis, m.matrix3.z_axis];
    let lengths = cols.map(|c| c.length());
    let s = lengths[0];
    let tol = 1e-4 * s;
    let equal = lengths.iter().all(|l| (l - s).abs() <= tol);
    let orthogonal = cols[0].dot(cols[1]).abs() <= tol * s
        && cols[1].dot(cols[2]).abs() <= tol * s
        && cols[0].dot(cols[2]).abs() <= tol * s;
    (equal && orthogonal && s > 0.0).then_some(s)
}
