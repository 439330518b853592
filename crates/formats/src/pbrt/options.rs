//! The rendering options: camera, film, sampler, integrator and pixel filter, and the
//! statements that are read past and ignored.

use super::Reader;
use super::lexer::Tok;
use super::params::Cursor;
use crate::error::FormatError;
use glam::{Mat4, Vec3};
use std::path::PathBuf;
use whitted_render::{Camera, Filter, Projection};

/// What a `Camera` statement said.
pub(super) struct CameraStatement {
    camera_from_world: Mat4,
    kind: String,
    fov: Option<f32>,
    screen_window: Option<Vec<f32>>,
    /// `lensradius` and `focaldistance` (pbrt-v4's defaults: 0 and 10⁶).
    lens: (f32, f32),
}

/// The statements whitted reads past: their arguments are read so that the next statement
/// starts in the right place.
const IGNORED: [&str; 8] = [
    "Accelerator",
    "ColorSpace",
    "Option",
    "MakeNamedMedium",
    "MediumInterface",
    "TransformTimes",
    "ActiveTransform",
    "Attribute",
];

/// The `Film` parameters that are read and ignored with a warning.
const IGNORED_FILM: [&str; 8] = [
    "cropwindow",
    "pixelbounds",
    "iso",
    "whitebalance",
    "sensor",
    "maxcomponentvalue",
    "savefp16",
    "diagonal",
];

impl Reader {
    /// A rendering option, or an ignored statement; `false` for another statement.
    pub(super) fn option(&mut self, name: &str, c: &mut Cursor) -> Result<bool, FormatError> {
        match name {
            "Camera" => self.with_params(c, |r, kind, p, at| {
                let camera_from_world = r.attrs.ctm;
                r.coordinate_systems.insert("camera".into(), camera_from_world.inverse());
                let fov = p.float_opt("fov");
                let window = p.floats("screenwindow").filter(|w| w.len() == 4);
                if kind != "perspective" && kind != "orthographic" {
                    r.warn("camera", at, format!("Camera \"{kind}\" is not supported; using a perspective camera"));
                }
                let lens = (p.float("lensradius", 0.0), p.float("focaldistance", 1e6));
                let _ = p.float("frameaspectratio", 0.0);
                r.camera = Some(CameraStatement { camera_from_world, kind, fov, screen_window: window, lens });
                Ok(())
            })?,
            "Film" => self.with_params(c, |r, kind, p, at| {
                if kind != "rgb" {
                    r.warn(
                        "film kind",
                        at,
                        format!("Film \"{kind}\": rendered as an RGB image (whitted writes no other kind of film)"),
                    );
                }
                let (w, h) = (p.int("xresolution", 1280), p.int("yresolution", 720));
                let max = i64::from(whitted_render::film::MAX_IMAGE_SIDE);
                if !(1..=max).contains(&w) || !(1..=max).contains(&h) {
                    return Err(FormatError::at(
                        at.clone(),
                        format!("Film: resolution {w}x{h} is out of range (1 to {max} per side)"),
                    ));
                }
                r.film = (w as u32, h as u32, p.string("filename").map(str::to_owned));
                for ignored in IGNORED_FILM {
                    let mut given = p.list.iter().filter(|q| q.name == ignored).peekable();
                    if given.peek().is_some() {
                        // Whatever its type (`string sensor`, `bool savefp16`): one warning.
                        given.for_each(|q| q.used.set(true));
                        r.warn(&format!("film {ignored}"), at, format!("Film \"{ignored}\" is ignored"));
                    }
                }
                Ok(())
            })?,
            "Sampler" => self.with_params(c, |r, kind, p, at| {
                if kind != "stratified" {
                    r.warn(
                        "sampler kind",
                        at,
                        format!("Sampler \"{kind}\": whitted takes its own stratified samples (pixelsamples is kept)"),
                    );
                }
                let spp = p.int("pixelsamples", 16).clamp(1, i64::from(whitted_render::film::MAX_SAMPLES_PER_PIXEL));
                r.builder.film.samples_per_pixel = spp as u32;
                let _ = p.int("seed", 0);
                Ok(())
            })?,
            "Integrator" => self.with_params(c, |r, kind, p, at| {
                r.builder.settings.max_depth =
                    p.int("maxdepth", 5).clamp(0, i64::from(whitted_render::scene::MAX_DEPTH_LIMIT)) as u32;
                if kind != "whitted" {
                    r.warn(
                        "integrator",
                        at,
                        format!("Integrator \"{kind}\": rendered with Whitted ray tracing (no global illumination)"),
                    );
                }
                p.use_all();
                Ok(())
            })?,
            "PixelFilter" => self.with_params(c, |r, kind, p, at| {
                let radius = p.float("xradius", if kind == "box" { 0.5 } else { 1.5 }).clamp(0.01, 8.0);
                let _ = p.float("yradius", radius);
                r.builder.film.filter = match kind.as_str() {
                    "box" => Filter::Box { radius },
                    "gaussian" => Filter::Gaussian { radius, sigma: p.float("sigma", 0.5).clamp(0.01, 8.0) },
                    other => {
                        r.warn(
                            "filter",
                            at,
                            format!("PixelFilter \"{other}\" is not supported; using a Gaussian of radius {radius}"),
                        );
                        p.use_all();
                        Filter::Gaussian { radius, sigma: radius / 3.0 }
                    }
                };
                Ok(())
            })?,
            _ if IGNORED.contains(&name) => self.ignored(name, c)?,
            _ => return Ok(false),
        }
        Ok(true)
    }

    /// Reads past an ignored statement's arguments, warning once (but for `Accelerator`:
    /// whitted chooses its own).
    fn ignored(&mut self, name: &str, c: &mut Cursor) -> Result<(), FormatError> {
        while let Some(Tok::Word(w)) = c.peek() {
            if !matches!(w.as_str(), "All" | "StartTime" | "EndTime" | "true" | "false") {
                break;
            }
            c.skip();
        }
        while matches!(c.peek(), Some(Tok::Num(_))) {
            c.skip();
        }
        let name_string = |t: Option<&Tok>| matches!(t, Some(Tok::Str(s)) if !s.contains(' '));
        if name_string(c.peek()) {
            c.skip();
        }
        if name == "MediumInterface" && name_string(c.peek()) {
            c.skip();
        }
        let p = c.params()?;
        p.use_all();
        if name != "Accelerator" {
            self.warn(name, &c.at(), format!("{name} is not supported and is ignored"));
        }
        Ok(())
    }

    /// Sets the film's size, the camera and the output file from what the statements said.
    pub(super) fn apply_camera_and_film(&mut self) -> Result<(), FormatError> {
        let (w, h, filename) = self.film.clone();
        self.builder.film.width = w;
        self.builder.film.height = h;
        if let Some(CameraStatement { camera_from_world, kind, fov, screen_window: window, lens }) =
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
            let invalid = |e: whitted_render::SceneError| FormatError::Invalid {
                path: PathBuf::from("camera"),
                message: e.to_string(),
            };
            let mut camera = Camera::from_frame(eye, forward, right, up, projection).map_err(invalid)?;
            if let Some(wnd) = window {
                camera = camera.with_screen_window([wnd[0], wnd[1], wnd[2], wnd[3]]).map_err(invalid)?;
            }
            camera = camera.with_lens(lens.0, lens.1).map_err(invalid)?;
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
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::pbrt::parse_pbrt;
    use std::path::Path;

    fn camera(statement: &str) -> Option<whitted_render::ThinLens> {
        let text = format!("{statement}\nWorldBegin\nShape \"sphere\" \"float radius\" 1\n");
        let loaded = parse_pbrt(&text, Path::new("t.pbrt")).unwrap();
        assert!(loaded.warnings.0.iter().all(|w| !w.to_string().contains("lens")), "{:?}", loaded.warnings.0);
        loaded.builder.build().unwrap().camera().lens()
    }

    #[test]
    fn what_is_not_rendered_as_asked_is_warned_about() {
        let warnings = |head: &str| -> Vec<String> {
            let text = format!("{head}\nWorldBegin\nShape \"sphere\" \"float radius\" 1\n");
            parse_pbrt(&text, Path::new("t.pbrt"))
                .unwrap()
                .warnings
                .0
                .iter()
                .map(ToString::to_string)
                .collect()
        };
        let quiet = warnings("Film \"rgb\"\nSampler \"stratified\"");
        assert!(quiet.is_empty(), "{quiet:?}");
        let noisy = warnings("Film \"gbuffer\"\nSampler \"zsobol\"");
        assert!(
            noisy.iter().any(|w| w.starts_with("t.pbrt:1:") && w.contains("Film \"gbuffer\"")),
            "{noisy:?}"
        );
        assert!(
            noisy.iter().any(|w| w.starts_with("t.pbrt:2:") && w.contains("Sampler \"zsobol\"")),
            "{noisy:?}"
        );
        let text = "WorldBegin\nMaterial \"diffuse\" \"texture displacement\" \"bumps\"\nShape \"sphere\"\n";
        let w: Vec<String> = parse_pbrt(text, Path::new("t.pbrt"))
            .unwrap()
            .warnings
            .0
            .iter()
            .map(ToString::to_string)
            .collect();
        // A displacement texture that was never made: warned, and no bump.
        assert!(w.iter().any(|w| w.contains("no texture named \"bumps\"")), "{w:?}");
    }

    #[test]
    fn lensradius_and_focaldistance_make_a_thin_lens() {
        let lens = camera(
            "Camera \"perspective\" \"float fov\" 40 \"float lensradius\" 0.3 \"float focaldistance\" 7",
        );
        assert_eq!(lens.map(|l| (l.radius, l.focus_distance)), Some((0.3, 7.0)));
        // pbrt-v4's defaults: no lens; a radius alone focuses at 10⁶.
        assert_eq!(camera("Camera \"perspective\""), None);
        assert_eq!(
            camera("Camera \"perspective\" \"float lensradius\" 0.1").map(|l| l.focus_distance),
            Some(1e6)
        );
        let bad = "Camera \"perspective\" \"float lensradius\" -1\nWorldBegin\n";
        assert!(parse_pbrt(bad, Path::new("t.pbrt")).is_err());
    }
}
