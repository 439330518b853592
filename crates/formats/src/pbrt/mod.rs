//! The pbrt-v4 scene format (Pharr, Jakob & Humphreys, pbrt-v4 User's Guide, "The
//! scene description format"), read into a Whitted scene. `docs/pbrt.md` says how each
//! statement, shape, material and light maps; anything unsupported gives one warning
//! naming the statement and where it is.

mod lexer;
mod params;

use crate::error::{FormatError, Location, Warnings};
use crate::io::read_text;
use crate::mesh_file::TextureCache;
use crate::ply::read_ply;
use crate::scene::LoadedScene;
use glam::{Mat4, Vec2, Vec3};
use lexer::{Tok, Token, tokenize};
use params::Params;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use whitted_geom::Sphere;
use whitted_render::{
    Camera, CheckerSpace, Dielectric, Filter, Light, Material, MaterialId, Mesh, MirrorFresnel, Projection,
    SceneBuilder, Texture,
};

/// The deepest chain of `Include`/`Import` accepted.
const MAX_INCLUDE_DEPTH: usize = 32;

/// Reads the pbrt-v4 scene at `path` (files it includes are read relative to the file
/// that includes them).
///
/// # Errors
/// A file cannot be read, a statement is malformed or unknown, a mesh it names cannot be
/// read, or an `Include` forms a cycle.
pub fn load_pbrt(path: &Path) -> Result<LoadedScene, FormatError> {
    let text = read_text(path)?;
    parse_pbrt(&text, path)
}

/// Reads pbrt-v4 scene `text`; `path` names it in messages, and files it includes are read
/// relative to its folder.
///
/// # Errors
/// As [`load_pbrt`].
pub fn parse_pbrt(text: &str, path: &Path) -> Result<LoadedScene, FormatError> {
    let mut r = Reader::new();
    r.text(path, text, &mut Vec::new())?;
    r.finish()
}

/// The graphics state of pbrt that `AttributeBegin` saves.
#[derive(Clone, Debug)]
struct Attributes {
    /// world_from_object (pbrt's current transformation matrix).
    ctm: Mat4,
    reverse_orientation: bool,
    material: MaterialId,
    /// An emitting area light: radiance and two-sidedness.
    area_light: Option<(Vec3, bool)>,
}

/// A shape recorded inside `ObjectBegin` … `ObjectEnd`, to be added per instance.
#[derive(Clone, Debug)]
enum Prototype {
    Mesh(Mesh, Attributes),
    Sphere(f32, Attributes),
}

/// What a `Camera` statement said.
struct CameraStatement {
    camera_from_world: Mat4,
    kind: String,
    fov: Option<f32>,
    screen_window: Option<Vec<f32>>,
}

struct Reader {
    builder: SceneBuilder,
    warnings: Warnings,
    warned: HashSet<String>,
    attrs: Attributes,
    stack: Vec<(Attributes, usize)>,
    coordinate_systems: HashMap<String, Mat4>,
    named_materials: HashMap<String, MaterialId>,
    textures: HashMap<String, Texture>,
    images: TextureCache,
    objects: HashMap<String, Vec<Prototype>>,
    defining: Option<(String, Vec<Prototype>)>,
    camera: Option<CameraStatement>,
    film: (u32, u32, Option<String>),
    output: Option<PathBuf>,
    in_world: bool,
}

/// The location of `offset` in `text` of `path`.
fn loc(path: &Path, text: &str, offset: usize) -> Location {
    Location::from_offset(path, text, offset)
}

impl Reader {
    fn new() -> Self {
        let mut builder = SceneBuilder::new();
        // pbrt's default material is diffuse with reflectance 0.5.
        let default = builder.add_material(Material {
            ambient: Vec3::ZERO,
            ..Material::matte("pbrt default", Vec3::splat(0.5))
        });
        builder.settings.ambient = Vec3::ZERO;
        builder.settings.background = Vec3::ZERO;
        builder.settings.max_depth = 5;
        builder.film.samples_per_pixel = 16;
        Self {
            builder,
            warnings: Warnings::default(),
            warned: HashSet::new(),
            attrs: Attributes {
                ctm: Mat4::IDENTITY,
                reverse_orientation: false,
                material: default,
                area_light: None,
            },
            stack: Vec::new(),
            coordinate_systems: HashMap::new(),
            named_materials: HashMap::new(),
            textures: HashMap::new(),
            images: TextureCache::default(),
            objects: HashMap::new(),
            defining: None,
            camera: None,
            film: (1280, 720, None),
            output: None,
            in_world: false,
        }
    }

    /// Records a warning once per kind of thing.
    fn warn(&mut self, key: &str, at: &Location, message: String) {
        if self.warned.insert(key.to_owned()) {
            self.warnings.push(format!("{at}: {message}"));
        }
    }

    fn file(&mut self, path: &Path, including: &mut Vec<PathBuf>) -> Result<(), FormatError> {
        let canonical = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
        if including.contains(&canonical) {
            let chain: Vec<String> =
                including.iter().chain([&canonical]).map(|p| p.display().to_string()).collect();
            return Err(FormatError::invalid(path, format!("Include cycle: {}", chain.join(" → "))));
        }
        if including.len() >= MAX_INCLUDE_DEPTH {
            return Err(FormatError::invalid(
                path,
                format!("Include nested more than {MAX_INCLUDE_DEPTH} deep"),
            ));
        }
        let text = read_text(path)?;
        self.text(path, &text, including)
    }

    fn text(&mut self, path: &Path, text: &str, including: &mut Vec<PathBuf>) -> Result<(), FormatError> {
        let canonical = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
        let tokens = tokenize(path, text)?;
        including.push(canonical);
        let result = self.statements(path, text, &tokens, including);
        including.pop();
        result
    }

    fn statements(
        &mut self,
        path: &Path,
        text: &str,
        tokens: &[Token],
        including: &mut Vec<PathBuf>,
    ) -> Result<(), FormatError> {
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let err = |offset: usize, msg: String| FormatError::at(loc(path, text, offset), msg);
        let mut i = 0;
        while i < tokens.len() {
            let t = &tokens[i];
            let Tok::Word(name) = &t.tok else {
                return Err(err(t.offset, format!("expected a statement, found {}", tok_text(&t.tok))));
            };
            let at = loc(path, text, t.offset);
            let start = t.offset;
            i += 1;
            // Helpers that read the statement's arguments.
            let nums = |n: usize, i: &mut usize| -> Result<Vec<f32>, FormatError> {
                let bracketed = matches!(tokens.get(*i), Some(Token { tok: Tok::Open, .. }));
                if bracketed {
                    *i += 1;
                }
                let mut v = Vec::with_capacity(n);
                for _ in 0..n {
                    match tokens.get(*i) {
                        Some(Token { tok: Tok::Num(x), .. }) if x.is_finite() => {
                            v.push(*x as f32);
                            *i += 1;
                        }
                        Some(t) => {
                            return Err(err(
                                t.offset,
                                format!("{name}: expected {n} numbers, found {}", tok_text(&t.tok)),
                            ));
                        }
                        None => {
                            return Err(err(
                                start,
                                format!("{name}: expected {n} numbers, found the end of the file"),
                            ));
                        }
                    }
                }
                if bracketed {
                    match tokens.get(*i) {
                        Some(Token { tok: Tok::Close, .. }) => *i += 1,
                        Some(t) => {
                            return Err(err(
                                t.offset,
                                format!("{name}: expected ']' after {n} numbers, found {}", tok_text(&t.tok)),
                            ));
                        }
                        None => return Err(err(start, format!("{name}: expected ']'"))),
                    }
                }
                Ok(v)
            };
            let string = |i: &mut usize| -> Result<String, FormatError> {
                match tokens.get(*i) {
                    Some(Token { tok: Tok::Str(s), .. }) => {
                        *i += 1;
                        Ok(s.clone())
                    }
                    Some(t) => Err(err(
                        t.offset,
                        format!("{name}: expected a quoted string, found {}", tok_text(&t.tok)),
                    )),
                    None => Err(err(
                        start,
                        format!("{name}: expected a quoted string, found the end of the file"),
                    )),
                }
            };
            match name.as_str() {
                "Identity" => self.attrs.ctm = Mat4::IDENTITY,
                "Translate" => {
                    let v = nums(3, &mut i)?;
                    self.concat(Mat4::from_translation(Vec3::new(v[0], v[1], v[2])));
                }
                "Scale" => {
                    let v = nums(3, &mut i)?;
                    self.concat(Mat4::from_scale(Vec3::new(v[0], v[1], v[2])));
                }
                "Rotate" => {
                    let v = nums(4, &mut i)?;
                    let axis = Vec3::new(v[1], v[2], v[3])
                        .try_normalize()
                        .ok_or_else(|| err(start, "Rotate: the axis must not be zero".into()))?;
                    self.concat(Mat4::from_axis_angle(axis, v[0].to_radians()));
                }
                "LookAt" => {
                    let v = nums(9, &mut i)?;
                    let m = look_at(
                        Vec3::new(v[0], v[1], v[2]),
                        Vec3::new(v[3], v[4], v[5]),
                        Vec3::new(v[6], v[7], v[8]),
                    )
                    .ok_or_else(|| {
                        err(
                            start,
                            "LookAt: eye and look-at point coincide, or up is parallel to the view".into(),
                        )
                    })?;
                    self.concat(m);
                }
                "Transform" | "ConcatTransform" => {
                    // Column-major: the 16 numbers are the matrix's columns in turn.
                    let m = Mat4::from_cols_slice(&nums(16, &mut i)?);
                    if name == "Transform" {
                        self.attrs.ctm = m;
                    } else {
                        self.concat(m);
                    }
                }
                "CoordinateSystem" => {
                    let n = string(&mut i)?;
                    self.coordinate_systems.insert(n, self.attrs.ctm);
                }
                "CoordSysTransform" => {
                    let n = string(&mut i)?;
                    match self.coordinate_systems.get(&n) {
                        Some(m) => self.attrs.ctm = *m,
                        None => self.warn(
                            &format!("coordsys {n}"),
                            &at,
                            format!("CoordSysTransform: no coordinate system named \"{n}\""),
                        ),
                    }
                }
                "ReverseOrientation" => self.attrs.reverse_orientation = !self.attrs.reverse_orientation,
                "AttributeBegin" | "TransformBegin" => self.stack.push((self.attrs.clone(), start)),
                "AttributeEnd" | "TransformEnd" => {
                    let Some((saved, _)) = self.stack.pop() else {
                        return Err(err(
                            start,
                            format!("{name} without a matching {}", name.replace("End", "Begin")),
                        ));
                    };
                    if name == "TransformEnd" {
                        self.attrs.ctm = saved.ctm;
                    } else {
                        self.attrs = saved;
                    }
                }
                "WorldBegin" => {
                    self.in_world = true;
                    self.coordinate_systems.insert("world".into(), Mat4::IDENTITY);
                    self.attrs.ctm = Mat4::IDENTITY;
                }
                "WorldEnd" => {}
                "Camera" => {
                    let kind = string(&mut i)?;
                    let p = params::parse(tokens, &mut i, path, text)?;
                    let camera_from_world = self.attrs.ctm;
                    self.coordinate_systems.insert("camera".into(), camera_from_world.inverse());
                    let fov = p.float_opt("fov");
                    let window = p.floats("screenwindow").filter(|w| w.len() == 4);
                    if kind != "perspective" && kind != "orthographic" {
                        self.warn(
                            "camera",
                            &at,
                            format!("Camera \"{kind}\" is not supported; using a perspective camera"),
                        );
                    }
                    let _ = p.float("lensradius", 0.0);
                    let _ = p.float("focaldistance", 1e6);
                    let _ = p.float("frameaspectratio", 0.0);
                    self.camera =
                        Some(CameraStatement { camera_from_world, kind, fov, screen_window: window });
                    self.report_unused(&p, "Camera");
                }
                "Film" => {
                    let _kind = string(&mut i)?;
                    let p = params::parse(tokens, &mut i, path, text)?;
                    let (w, h) = (p.int("xresolution", 1280), p.int("yresolution", 720));
                    if !(1..=i64::from(whitted_render::film::MAX_IMAGE_SIDE)).contains(&w)
                        || !(1..=i64::from(whitted_render::film::MAX_IMAGE_SIDE)).contains(&h)
                    {
                        return Err(err(
                            start,
                            format!(
                                "Film: resolution {w}x{h} is out of range (1 to {} per side)",
                                whitted_render::film::MAX_IMAGE_SIDE
                            ),
                        ));
                    }
                    self.film = (w as u32, h as u32, p.string("filename").map(str::to_owned));
                    for ignored in [
                        "cropwindow",
                        "pixelbounds",
                        "iso",
                        "whitebalance",
                        "sensor",
                        "maxcomponentvalue",
                        "savefp16",
                        "diagonal",
                    ] {
                        if p.list.iter().any(|q| q.name == ignored) {
                            let _ = p.floats(ignored);
                            self.warn(
                                &format!("film {ignored}"),
                                &at,
                                format!("Film \"{ignored}\" is ignored"),
                            );
                        }
                    }
                    self.report_unused(&p, "Film");
                }
                "Sampler" => {
                    let _kind = string(&mut i)?;
                    let p = params::parse(tokens, &mut i, path, text)?;
                    let spp = p
                        .int("pixelsamples", 16)
                        .clamp(1, i64::from(whitted_render::film::MAX_SAMPLES_PER_PIXEL));
                    self.builder.film.samples_per_pixel = spp as u32;
                    let _ = p.int("seed", 0);
                    self.report_unused(&p, "Sampler");
                }
                "Integrator" => {
                    let kind = string(&mut i)?;
                    let p = params::parse(tokens, &mut i, path, text)?;
                    self.builder.settings.max_depth =
                        p.int("maxdepth", 5).clamp(0, i64::from(whitted_render::scene::MAX_DEPTH_LIMIT))
                            as u32;
                    if kind != "whitted" {
                        self.warn("integrator", &at, format!("Integrator \"{kind}\": rendered with Whitted ray tracing (no global illumination)"));
                    }
                    for q in &p.list {
                        q.used.set(true);
                    }
                }
                "PixelFilter" => {
                    let kind = string(&mut i)?;
                    let p = params::parse(tokens, &mut i, path, text)?;
                    let radius = p.float("xradius", if kind == "box" { 0.5 } else { 1.5 }).clamp(0.01, 8.0);
                    let _ = p.float("yradius", radius);
                    self.builder.film.filter = match kind.as_str() {
                        "box" => Filter::Box { radius },
                        "gaussian" => {
                            Filter::Gaussian { radius, sigma: p.float("sigma", 0.5).clamp(0.01, 8.0) }
                        }
                        other => {
                            self.warn("filter", &at, format!("PixelFilter \"{other}\" is not supported; using a Gaussian of radius {radius}"));
                            for q in &p.list {
                                q.used.set(true);
                            }
                            Filter::Gaussian { radius, sigma: radius / 3.0 }
                        }
                    };
                    self.report_unused(&p, "PixelFilter");
                }
                "Accelerator" | "ColorSpace" | "Option" | "MakeNamedMedium" | "MediumInterface"
                | "TransformTimes" | "ActiveTransform" | "Attribute" => {
                    // Read the arguments so the next statement starts in the right place.
                    while let Some(Token { tok: Tok::Word(w), .. }) = tokens.get(i) {
                        if !matches!(w.as_str(), "All" | "StartTime" | "EndTime" | "true" | "false") {
                            break;
                        }
                        i += 1;
                    }
                    while matches!(tokens.get(i), Some(Token { tok: Tok::Num(_), .. })) {
                        i += 1;
                    }
                    if matches!(tokens.get(i), Some(Token { tok: Tok::Str(s), .. }) if !s.contains(' ')) {
                        i += 1;
                    }
                    if name == "MediumInterface"
                        && matches!(tokens.get(i), Some(Token { tok: Tok::Str(s), .. }) if !s.contains(' '))
                    {
                        i += 1;
                    }
                    let p = params::parse(tokens, &mut i, path, text)?;
                    for q in &p.list {
                        q.used.set(true);
                    }
                    if name != "Accelerator" {
                        self.warn(name, &at, format!("{name} is not supported and is ignored"));
                    }
                }
                "Include" | "Import" => {
                    let f = string(&mut i)?;
                    let target = dir.join(&f);
                    if !target.exists() {
                        return Err(err(
                            start,
                            format!("{name}: cannot read \"{}\": file not found", target.display()),
                        ));
                    }
                    self.file(&target, including)?;
                }
                "MakeNamedMaterial" => {
                    let n = string(&mut i)?;
                    let p = params::parse(tokens, &mut i, path, text)?;
                    let kind = p.string("type").unwrap_or("diffuse").to_owned();
                    let m = self.material(&n, &kind, &p, &at, &dir)?;
                    let id = self.builder.add_material(m);
                    self.named_materials.insert(n, id);
                    self.report_unused(&p, "MakeNamedMaterial");
                }
                "Material" => {
                    let kind = string(&mut i)?;
                    let p = params::parse(tokens, &mut i, path, text)?;
                    let m = self.material(&kind, &kind, &p, &at, &dir)?;
                    self.attrs.material = self.builder.add_material(m);
                    self.report_unused(&p, "Material");
                }
                "NamedMaterial" => {
                    let n = string(&mut i)?;
                    self.attrs.material = *self.named_materials.get(&n).ok_or_else(|| {
                        err(start, format!("NamedMaterial: no material named \"{n}\" has been made"))
                    })?;
                }
                "Texture" => {
                    let n = string(&mut i)?;
                    let ty = string(&mut i)?;
                    let class = string(&mut i)?;
                    let p = params::parse(tokens, &mut i, path, text)?;
                    if ty == "spectrum" || ty == "color" {
                        if let Some(t) = self.texture(&class, &p, &at, &dir)? {
                            self.textures.insert(n, t);
                        }
                    } else {
                        for q in &p.list {
                            q.used.set(true);
                        }
                        self.warn(
                            "float texture",
                            &at,
                            format!("Texture \"{n}\": float textures are not supported"),
                        );
                    }
                    self.report_unused(&p, "Texture");
                }
                "LightSource" => {
                    let kind = string(&mut i)?;
                    let p = params::parse(tokens, &mut i, path, text)?;
                    self.light(&kind, &p, &at)?;
                    self.report_unused(&p, "LightSource");
                }
                "AreaLightSource" => {
                    let kind = string(&mut i)?;
                    let p = params::parse(tokens, &mut i, path, text)?;
                    if kind != "diffuse" {
                        self.warn(
                            "arealight",
                            &at,
                            format!("AreaLightSource \"{kind}\" is not supported; treated as \"diffuse\""),
                        );
                    }
                    let l = p.colour("L").unwrap_or(Vec3::ONE) * p.float("scale", 1.0);
                    let _ = p.float("power", 0.0);
                    let _ = p.string("filename");
                    self.attrs.area_light = Some((l, p.bool("twosided", false)));
                    self.report_unused(&p, "AreaLightSource");
                }
                "Shape" => {
                    let kind = string(&mut i)?;
                    let p = params::parse(tokens, &mut i, path, text)?;
                    self.shape(&kind, &p, &at, &dir)?;
                    self.report_unused(&p, &format!("Shape \"{kind}\""));
                }
                "ObjectBegin" => {
                    let n = string(&mut i)?;
                    self.stack.push((self.attrs.clone(), start));
                    self.defining = Some((n, Vec::new()));
                }
                "ObjectEnd" => {
                    let Some((n, shapes)) = self.defining.take() else {
                        return Err(err(start, "ObjectEnd without ObjectBegin".into()));
                    };
                    self.objects.insert(n, shapes);
                    if let Some((saved, _)) = self.stack.pop() {
                        self.attrs = saved;
                    }
                }
                "ObjectInstance" => {
                    let n = string(&mut i)?;
                    let shapes = self
                        .objects
                        .get(&n)
                        .cloned()
                        .ok_or_else(|| err(start, format!("ObjectInstance: no object named \"{n}\"")))?;
                    let instance = self.attrs.ctm;
                    for s in shapes {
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
                other => return Err(err(start, format!("unknown statement \"{other}\""))),
            }
        }
        Ok(())
    }

    fn concat(&mut self, m: Mat4) {
        self.attrs.ctm *= m;
    }

    fn report_unused(&mut self, p: &Params<'_>, what: &str) {
        for (at, param) in p.unused() {
            self.warn(&format!("{what} {param}"), &at, format!("{what}: parameter \"{param}\" is not used"));
        }
    }

    /// A colour parameter or a texture reference.
    fn colour_or_texture(&mut self, p: &Params<'_>, name: &str, default: Vec3, at: &Location) -> Texture {
        if let Some(t) = p.texture(name) {
            return match self.textures.get(t) {
                Some(tex) => tex.clone(),
                None => {
                    self.warn(
                        &format!("texture {t}"),
                        at,
                        format!("no texture named \"{t}\"; using the constant {default}"),
                    );
                    Texture::Constant(default)
                }
            };
        }
        Texture::Constant(p.colour(name).unwrap_or(default))
    }

    fn texture(
        &mut self,
        class: &str,
        p: &Params<'_>,
        at: &Location,
        dir: &Path,
    ) -> Result<Option<Texture>, FormatError> {
        match class {
            "checkerboard" => {
                let (su, sv) = (p.float("uscale", 1.0), p.float("vscale", 1.0));
                if (su - sv).abs() > 1e-6 {
                    self.warn(
                        "checker scale",
                        at,
                        "checkerboard: different uscale and vscale; using uscale for both".into(),
                    );
                }
                let even = self.colour_or_texture(p, "tex1", Vec3::ONE, at);
                let odd = self.colour_or_texture(p, "tex2", Vec3::ZERO, at);
                let solid = |t: Texture| if let Texture::Constant(c) = t { c } else { Vec3::splat(0.5) };
                let space = if p.int("dimension", 2) == 3 { CheckerSpace::World } else { CheckerSpace::Uv };
                let _ = p.string("mapping");
                Ok(Some(Texture::Checker {
                    even: solid(even),
                    odd: solid(odd),
                    scale: su.abs().max(1e-6),
                    space,
                }))
            }
            "imagemap" => {
                let Some(f) = p.string("filename") else {
                    self.warn("imagemap", at, "imagemap without a filename; ignored".into());
                    return Ok(None);
                };
                let file = dir.join(f);
                let image = self
                    .images
                    .get(&file)
                    .map_err(|e| FormatError::at(at.clone(), format!("Texture imagemap: {e}")))?;
                let scale = p.float("scale", 1.0);
                let _ = p.string("wrap");
                let _ = p.string("filter");
                let _ = p.string("encoding");
                let _ = p.bool("invert", false);
                Ok(Some(Texture::Image {
                    image,
                    tint: Vec3::splat(scale),
                    scale: Vec2::new(p.float("uscale", 1.0), p.float("vscale", 1.0)),
                }))
            }
            "constant" => Ok(Some(Texture::Constant(p.colour("value").unwrap_or(Vec3::ONE)))),
            "scale" => {
                let t = self.colour_or_texture(p, "tex", Vec3::ONE, at);
                let s = p.float("scale", 1.0);
                Ok(Some(match t {
                    Texture::Constant(c) => Texture::Constant(c * s),
                    other => other,
                }))
            }
            other => {
                for q in &p.list {
                    q.used.set(true);
                }
                self.warn(
                    &format!("texture {other}"),
                    at,
                    format!("Texture class \"{other}\" is not supported; ignored"),
                );
                Ok(None)
            }
        }
    }

    /// A pbrt material as a Whitted material (see `docs/pbrt.md`).
    fn material(
        &mut self,
        name: &str,
        kind: &str,
        p: &Params<'_>,
        at: &Location,
        _dir: &Path,
    ) -> Result<Material, FormatError> {
        let roughness = || {
            let r = p
                .float_opt("roughness")
                .unwrap_or_else(|| 0.5 * (p.float("uroughness", 0.0) + p.float("vroughness", 0.0)));
            let alpha = if p.bool("remaproughness", true) { r.max(0.0).sqrt() } else { r.max(0.0) };
            alpha.max(1e-4)
        };
        // The Phong exponent of a microfacet roughness α: n = 2/α² − 2 (Walter et al. 2007,
        // "Microfacet Models for Refraction", eq. 30).
        let exponent = |alpha: f32| (2.0 / (alpha * alpha) - 2.0).clamp(1.0, 10_000.0);
        let base = Material { name: name.to_owned(), ambient: Vec3::ZERO, ..Material::default() };
        let m = match kind {
            "diffuse" => {
                Material { diffuse: self.colour_or_texture(p, "reflectance", Vec3::splat(0.5), at), ..base }
            }
            "conductor" => {
                let alpha = roughness();
                let f0 = match p.colour("reflectance") {
                    Some(r) => r,
                    None => {
                        let (eta, k) = match (p.colour("eta"), p.colour("k")) {
                            (Some(e), Some(k)) => (e, k),
                            _ => {
                                if let Some(n) = p.named_spectrum("eta").or_else(|| p.named_spectrum("k")) {
                                    self.warn(
                                        &format!("spectrum {n}"),
                                        at,
                                        format!("named spectrum \"{n}\" is not supported; using copper"),
                                    );
                                }
                                // Copper at ~650, 550, 450 nm (Palik 1985), pbrt's default.
                                (Vec3::new(0.2, 0.92, 1.1), Vec3::new(3.9, 2.45, 2.14))
                            }
                        };
                        // Normal-incidence reflectance of a conductor: ((η−1)² + k²)/((η+1)² + k²).
                        ((eta - Vec3::ONE).powf(2.0) + k * k) / ((eta + Vec3::ONE).powf(2.0) + k * k)
                    }
                };
                Material {
                    diffuse: Texture::Constant(Vec3::ZERO),
                    specular: f0,
                    exponent: exponent(alpha),
                    mirror: f0,
                    mirror_fresnel: MirrorFresnel::Schlick,
                    ..base
                }
            }
            "dielectric" | "thindielectric" => {
                let eta = p.float_opt("eta").or_else(|| p.colour("eta").map(|c| c.x)).unwrap_or(1.5);
                let alpha = roughness();
                if kind == "thindielectric" {
                    self.warn("thindielectric", at, "thindielectric is rendered as a dielectric".into());
                }
                Material {
                    diffuse: Texture::Constant(Vec3::ZERO),
                    specular: Vec3::ONE,
                    exponent: exponent(alpha.max(0.01)),
                    dielectric: Some(Dielectric {
                        ior: eta.max(1e-3),
                        transmit: Vec3::ONE,
                        absorption: Vec3::ZERO,
                    }),
                    ..base
                }
            }
            "coateddiffuse" => {
                let eta = p.float("interface.eta", 1.5).max(1e-3);
                let _ = p.float("thickness", 0.01);
                let f0 = ((eta - 1.0) / (eta + 1.0)).powi(2);
                Material {
                    diffuse: self.colour_or_texture(p, "reflectance", Vec3::splat(0.5), at),
                    specular: Vec3::splat(f0 * 4.0),
                    exponent: exponent(roughness().max(0.02)),
                    mirror: Vec3::splat(f0),
                    mirror_fresnel: MirrorFresnel::Schlick,
                    ..base
                }
            }
            "interface" => Material {
                diffuse: Texture::Constant(Vec3::ZERO),
                dielectric: Some(Dielectric { ior: 1.0, transmit: Vec3::ONE, absorption: Vec3::ZERO }),
                ..base
            },
            other => {
                for q in &p.list {
                    q.used.set(true);
                }
                self.warn(
                    &format!("material {other}"),
                    at,
                    format!("material \"{other}\" is not supported; using a grey diffuse material"),
                );
                Material { diffuse: Texture::Constant(Vec3::splat(0.5)), ..base }
            }
        };
        for q in p.list.iter().filter(|q| ["displacement", "normalmap", "type"].contains(&q.name.as_str())) {
            q.used.set(true);
        }
        m.validate().map_err(|e| FormatError::at(at.clone(), e.to_string()))?;
        Ok(m)
    }

    fn light(&mut self, kind: &str, p: &Params<'_>, at: &Location) -> Result<(), FormatError> {
        let ctm = self.attrs.ctm;
        let scale = p.float("scale", 1.0);
        let _ = p.float("power", 0.0);
        let light = match kind {
            "point" => Light::Point {
                position: ctm.transform_point3(p.vec3("from", Vec3::ZERO)),
                intensity: p.colour("I").unwrap_or(Vec3::ONE) * scale,
            },
            "spot" => {
                let from = p.vec3("from", Vec3::ZERO);
                let to = p.vec3("to", Vec3::Z);
                let cone = p.float("coneangle", 30.0).clamp(0.0, 180.0);
                let delta = p.float("conedelta", 5.0).clamp(0.0, cone);
                let direction = ctm
                    .transform_vector3(to - from)
                    .try_normalize()
                    .ok_or_else(|| FormatError::at(at.clone(), "spot light: from and to coincide"))?;
                Light::Spot {
                    position: ctm.transform_point3(from),
                    direction,
                    intensity: p.colour("I").unwrap_or(Vec3::ONE) * scale,
                    cos_cone: cone.to_radians().cos(),
                    cos_falloff_start: (cone - delta).to_radians().cos(),
                }
            }
            "distant" => {
                let from = p.vec3("from", Vec3::ZERO);
                let to = p.vec3("to", Vec3::Z);
                let direction = ctm
                    .transform_vector3(to - from)
                    .try_normalize()
                    .ok_or_else(|| FormatError::at(at.clone(), "distant light: from and to coincide"))?;
                Light::Directional { direction, irradiance: p.colour("L").unwrap_or(Vec3::ONE) * scale }
            }
            "infinite" => {
                if p.string("filename").is_some() {
                    self.warn("envmap", at, "infinite light with an environment map: its image is not supported; using L (or 1) as a constant background".into());
                }
                let _ = p.vec3s("portal");
                let _ = p.string("illuminance");
                self.builder.settings.background = p.colour("L").unwrap_or(Vec3::ONE) * scale;
                return Ok(());
            }
            other => {
                for q in &p.list {
                    q.used.set(true);
                }
                self.warn(
                    &format!("light {other}"),
                    at,
                    format!("LightSource \"{other}\" is not supported; ignored"),
                );
                return Ok(());
            }
        };
        self.builder.add_light(light).map_err(|e| FormatError::at(at.clone(), e.to_string()))
    }

    fn shape(&mut self, kind: &str, p: &Params<'_>, at: &Location, dir: &Path) -> Result<(), FormatError> {
        let bad = |msg: String| FormatError::at(at.clone(), format!("Shape \"{kind}\": {msg}"));
        let mut mesh = match kind {
            "trianglemesh" | "bilinearmesh" => {
                let positions = p.vec3s("P").ok_or_else(|| bad("needs \"point3 P\"".into()))?;
                let n = positions.len();
                let raw = p.ints("indices").map(<[f64]>::to_vec);
                let per = if kind == "trianglemesh" { 3 } else { 4 };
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
                        // A bilinear patch p00 p10 p01 p11 as two triangles.
                        let (a, b, cc, d) = (check(c[0])?, check(c[1])?, check(c[2])?, check(c[3])?);
                        indices.push([a, b, d]);
                        indices.push([a, d, cc]);
                    }
                }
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
                Mesh { positions, normals, uvs, indices, materials: vec![self.attrs.material] }
            }
            "plymesh" => {
                let f = p.string("filename").ok_or_else(|| bad("needs \"string filename\"".into()))?;
                let file = dir.join(f);
                let _ = p.string("displacement");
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
                Mesh {
                    positions: m.positions,
                    normals: m.normals,
                    uvs: m.uvs,
                    indices: m.indices,
                    materials: vec![self.attrs.material],
                }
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
                for q in &p.list {
                    q.used.set(true);
                }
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

    /// Adds a mesh in object space under `a` (its transform, orientation and area light).
    fn add_mesh_with(&mut self, mesh: &mut Mesh, a: &Attributes, at: &Location) -> Result<(), FormatError> {
        let affine = glam::Affine3A::from_mat4(a.ctm);
        mesh.transform(&affine);
        // pbrt's geometric normal follows the shading normals when there are any, else the
        // winding, flipped by ReverseOrientation (pbrt-v4 §6.5.3).
        if a.reverse_orientation && mesh.normals.is_empty() {
            for t in &mut mesh.indices {
                t.swap(1, 2);
            }
        }
        if let Some((radiance, two_sided)) = a.area_light {
            mesh.materials = vec![self.builder.add_material(Material::emitter("pbrt area light", radiance))];
            match as_parallelogram(mesh) {
                Some((corner, edge_u, edge_v)) => {
                    let sides: &[bool] = if two_sided { &[false, true] } else { &[false] };
                    for &flip in sides {
                        let (u, v) = if flip { (edge_v, edge_u) } else { (edge_u, edge_v) };
                        let light = Light::Rect { corner, edge_u: u, edge_v: v, radiance, samples: 16 };
                        self.builder.add_light(light).map_err(|e| FormatError::at(at.clone(), e.to_string()))?;
                    }
                }
                None => self.warn("area mesh", at, "an area light on a mesh that is not a parallelogram is seen, but does not light the scene".into()),
            }
        }
        self.builder.add_mesh(std::mem::take(mesh)).map_err(|e| FormatError::at(at.clone(), e.to_string()))
    }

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
        if let Some((radiance, _)) = a.area_light {
            let light = Light::Sphere { sphere, radiance, samples: 16 };
            return self
                .builder
                .add_visible_area_light(light)
                .map_err(|e| FormatError::at(at.clone(), e.to_string()));
        }
        self.builder.add_sphere(sphere, a.material).map_err(|e| FormatError::at(at.clone(), e.to_string()))
    }

    fn finish(mut self) -> Result<LoadedScene, FormatError> {
        let (w, h, filename) = self.film.clone();
        self.builder.film.width = w;
        self.builder.film.height = h;
        if let Some(CameraStatement { camera_from_world, kind, fov, screen_window: window }) =
            self.camera.take()
        {
            let world_from_camera = camera_from_world.inverse();
            let eye = world_from_camera.transform_point3(Vec3::ZERO);
            let forward = world_from_camera.transform_vector3(Vec3::Z);
            let right = world_from_camera.transform_vector3(Vec3::X);
            let up = world_from_camera.transform_vector3(Vec3::Y);
            let projection = if kind == "orthographic" {
                Projection::Orthographic { size: 2.0 }
            } else {
                Projection::Perspective { fov_degrees: fov.unwrap_or(90.0).clamp(1e-3, 179.9) }
            };
            let mut camera = Camera::from_frame(eye, forward, right, up, projection).map_err(|e| {
                FormatError::Invalid { path: PathBuf::from("camera"), message: e.to_string() }
            })?;
            if let Some(wnd) = window {
                camera = camera.with_screen_window([wnd[0], wnd[1], wnd[2], wnd[3]]).map_err(|e| {
                    FormatError::Invalid { path: PathBuf::from("camera"), message: e.to_string() }
                })?;
            }
            self.builder.set_camera(camera);
        }
        if let Some(f) = filename {
            let p = PathBuf::from(f);
            self.output =
                Some(match p.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).as_deref() {
                    Some("png" | "exr" | "pfm") => p,
                    _ => p.with_extension("png"),
                });
        }
        if let Some((_, start)) = self.stack.last() {
            self.warnings.push(format!("an AttributeBegin at byte {start} has no AttributeEnd"));
        }
        Ok(LoadedScene { builder: self.builder, output: self.output, exposure: 0.0, warnings: self.warnings })
    }
}

fn tok_text(t: &Tok) -> String {
    match t {
        Tok::Word(w) => format!("\"{w}\""),
        Tok::Str(s) => format!("the string \"{s}\""),
        Tok::Num(v) => format!("the number {v}"),
        Tok::Open => "'['".into(),
        Tok::Close => "']'".into(),
    }
}

/// pbrt's `LookAt` as a camera_from_world matrix in its left-handed convention:
/// right = up × dir (pbrt-v4, `LookAt` in util/transform.cpp; §3.9.5).
fn look_at(eye: Vec3, target: Vec3, up: Vec3) -> Option<Mat4> {
    let dir = (target - eye).try_normalize()?;
    let right = up.try_normalize()?.cross(dir).try_normalize()?;
    let new_up = dir.cross(right);
    let world_from_camera =
        Mat4::from_cols(right.extend(0.0), new_up.extend(0.0), dir.extend(0.0), eye.extend(1.0));
    let m = world_from_camera.inverse();
    m.is_finite().then_some(m)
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
