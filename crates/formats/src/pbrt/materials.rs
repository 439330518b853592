//! Materials and textures: `Material`, `MakeNamedMaterial`, `NamedMaterial` and
//! `Texture`, each pbrt material mapped to a Whitted one (see `docs/pbrt.md`).

use super::Reader;
use super::params::{Cursor, Params};
use super::spectra::Spectral;
use crate::error::{FormatError, Location};
use crate::spectrum::{Spectrum, SpectrumUse, conductor_f0};
use glam::{Vec2, Vec3};
use whitted_render::{
    CheckerSpace, Dielectric, Material, MaterialId, MirrorFresnel, Mix, NormalMap, Roughness, Texture,
};

impl Reader {
    /// A material or texture statement; `false` for another statement.
    pub(super) fn material_statement(&mut self, name: &str, c: &mut Cursor) -> Result<bool, FormatError> {
        match name {
            "MakeNamedMaterial" => self.with_params(c, |r, n, p, at| {
                let kind = p.string("type").unwrap_or("diffuse").to_owned();
                let m = r.material(&n, &kind, p, at)?;
                let id = r.add_material(m, &kind);
                r.named_materials.insert(n, id);
                Ok(())
            })?,
            "Material" => self.with_params(c, |r, kind, p, at| {
                let m = r.material(&kind, &kind, p, at)?;
                r.attrs.material = r.add_material(m, &kind);
                Ok(())
            })?,
            "NamedMaterial" => {
                let n = c.string()?;
                self.attrs.material = *self.named_materials.get(&n).ok_or_else(|| {
                    c.error(format!("NamedMaterial: no material named \"{n}\" has been made"))
                })?;
            }
            "Texture" => {
                let n = c.string()?;
                let ty = c.string()?;
                self.with_params(c, |r, class, p, at| {
                    let float = match ty.as_str() {
                        "spectrum" | "color" => false,
                        "float" => true,
                        other => {
                            p.use_all();
                            r.warn(
                                &format!("texture type {other}"),
                                at,
                                format!(
                                    "Texture \"{n}\": type \"{other}\" is neither float nor spectrum; ignored"
                                ),
                            );
                            return Ok(());
                        }
                    };
                    if let Some(t) = r.texture(&class, p, at, float)? {
                        if float {
                            r.float_textures.insert(n, t)
                        } else {
                            r.textures.insert(n, t)
                        };
                    }
                    Ok(())
                })?;
            }
            _ => return Ok(false),
        }
        Ok(true)
    }

    /// A colour parameter or a texture reference.
    /// Adds material `m` of pbrt kind `kind` to the scene, noting the kinds that are no
    /// surface (`""`, `"interface"`: see `Reader::no_surface`).
    fn add_material(&mut self, m: Material, kind: &str) -> MaterialId {
        let id = self.builder.add_material(m);
        if matches!(kind, "" | "interface") {
            self.no_surface.insert(id);
        }
        id
    }

    fn colour_or_texture(
        &mut self,
        p: &Params,
        name: &str,
        default: Vec3,
        at: &Location,
    ) -> Result<Texture, FormatError> {
        self.value_or_texture(p, name, default, at, false)
    }

    /// A float parameter or a float texture reference, as a texture of greys.
    fn float_or_texture(
        &mut self,
        p: &Params,
        name: &str,
        default: f32,
        at: &Location,
    ) -> Result<Texture, FormatError> {
        self.value_or_texture(p, name, Vec3::splat(default), at, true)
    }

    /// A colour (or, when `float`, a float) parameter, or a reference to a texture of
    /// that kind.
    fn value_or_texture(
        &mut self,
        p: &Params,
        name: &str,
        default: Vec3,
        at: &Location,
        float: bool,
    ) -> Result<Texture, FormatError> {
        if let Some(t) = p.texture(name) {
            let textures = if float { &self.float_textures } else { &self.textures };
            return Ok(match textures.get(t) {
                Some(tex) => tex.clone(),
                None => {
                    self.warn(
                        &format!("texture {t}"),
                        at,
                        format!("no texture named \"{t}\"; using the constant {default}"),
                    );
                    Texture::Constant(default)
                }
            });
        }
        if float {
            return Ok(Texture::Constant(p.float_opt(name).map_or(default, Vec3::splat)));
        }
        Ok(Texture::Constant(self.colour(p, name, SpectrumUse::Reflectance)?.unwrap_or(default)))
    }

    /// A `Texture` of `class`, or `None` for an unsupported one (warned about).
    fn texture(
        &mut self,
        class: &str,
        p: &Params,
        at: &Location,
        float: bool,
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
                let even = self.value_or_texture(p, "tex1", Vec3::ONE, at, float)?;
                let odd = self.value_or_texture(p, "tex2", Vec3::ZERO, at, float)?;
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
                let file = self.base.join(f);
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
            "constant" => match self.value_or_texture(p, "value", Vec3::ONE, at, float)? {
                c @ Texture::Constant(_) => Ok(Some(c)),
                _ => Ok(Some(Texture::Constant(Vec3::ONE))),
            },
            "scale" => {
                let t = self.value_or_texture(p, "tex", Vec3::ONE, at, float)?;
                let s = p.float("scale", 1.0);
                Ok(Some(match t {
                    Texture::Constant(c) => Texture::Constant(c * s),
                    Texture::Checker { even, odd, scale, space } => {
                        Texture::Checker { even: even * s, odd: odd * s, scale, space }
                    }
                    Texture::Image { image, tint, scale } => Texture::Image { image, tint: tint * s, scale },
                }))
            }
            other => {
                p.use_all();
                self.warn(
                    &format!("texture {other}"),
                    at,
                    format!("Texture class \"{other}\" is not supported; ignored"),
                );
                Ok(None)
            }
        }
    }

    /// The normal-incidence reflectance of the conductor of parameters `{prefix}reflectance`,
    /// or `{prefix}eta` and `{prefix}k` (pbrt-v4's defaults: copper's measured spectra), seen
    /// from a medium of index `outside`. Spectra are combined per wavelength, then turned
    /// into a colour; RGB values per channel.
    fn conductor_reflectance(&mut self, p: &Params, prefix: &str, outside: f32) -> Result<Vec3, FormatError> {
        if let Some(r) = self.colour(p, &format!("{prefix}reflectance"), SpectrumUse::Reflectance)? {
            return Ok(r);
        }
        let named =
            |n: &str| Spectral::Spectrum(Spectrum::named(n).unwrap_or_else(|| Spectrum::constant(1.0)));
        let eta = self.spectral(p, &format!("{prefix}eta"))?.unwrap_or_else(|| named("metal-Cu-eta"));
        let k = self.spectral(p, &format!("{prefix}k"))?.unwrap_or_else(|| named("metal-Cu-k"));
        Ok(match (&eta, &k) {
            (Spectral::Spectrum(e), Spectral::Spectrum(k)) => {
                e.combine(k, |e, k| conductor_f0(e, k, outside)).to_rgb(SpectrumUse::Reflectance)
            }
            _ => {
                let (e, k) = (eta.rgb(SpectrumUse::Reflectance), k.rgb(SpectrumUse::Reflectance));
                Vec3::new(
                    conductor_f0(e.x, k.x, outside),
                    conductor_f0(e.y, k.y, outside),
                    conductor_f0(e.z, k.z, outside),
                )
            }
        })
    }

    /// The highlight of the microfacet roughness `{prefix}roughness` (or the mean of
    /// `{prefix}uroughness` and `{prefix}vroughness`, default 0), each a float or a float
    /// texture, remapped as `remaproughness` says, α at least `min_alpha`: the Phong
    /// exponent of a constant roughness (`roughness_exponent`), or, for a texture, the
    /// textures that set it point by point (the exponent is then that of their value at uv
    /// (0, 0), not used).
    fn roughness(
        &mut self,
        p: &Params,
        prefix: &str,
        min_alpha: f32,
        at: &Location,
    ) -> Result<(f32, Option<Roughness>), FormatError> {
        let name = format!("{prefix}roughness");
        let (u, v) = if p.texture(&name).is_some() || p.float_opt(&name).is_some() {
            let t = self.float_or_texture(p, &name, 0.0, at)?;
            (t.clone(), t)
        } else {
            (
                self.float_or_texture(p, &format!("{prefix}uroughness"), 0.0, at)?,
                self.float_or_texture(p, &format!("{prefix}vroughness"), 0.0, at)?,
            )
        };
        let r = Roughness { u, v, remap: p.bool("remaproughness", true), min_alpha };
        let exponent = r.exponent(Vec2::ZERO, Vec3::ZERO);
        let varies = !matches!((&r.u, &r.v), (Texture::Constant(_), Texture::Constant(_)));
        Ok((exponent, varies.then_some(r)))
    }

    /// A pbrt material as a Whitted material (see `docs/pbrt.md`).
    fn material(
        &mut self,
        name: &str,
        kind: &str,
        p: &Params,
        at: &Location,
    ) -> Result<Material, FormatError> {
        let base = Material { name: name.to_owned(), ambient: Vec3::ZERO, ..Material::default() };
        let m = match kind {
            "diffuse" => {
                Material { diffuse: self.colour_or_texture(p, "reflectance", Vec3::splat(0.5), at)?, ..base }
            }
            "conductor" => {
                let (exponent, roughness) = self.roughness(p, "", 0.0, at)?;
                let f0 = self.conductor_reflectance(p, "", 1.0)?;
                Material {
                    diffuse: Texture::Constant(Vec3::ZERO),
                    specular: f0,
                    exponent,
                    roughness,
                    mirror: f0,
                    mirror_fresnel: MirrorFresnel::Schlick,
                    ..base
                }
            }
            "coatedconductor" => {
                // A conductor under a clear coat: the coat's normal-incidence reflectance
                // F_c, then the light the coat lets through bouncing between the metal (its
                // F₀ seen from inside the coat, F_m) and the coat's underside (F_c again):
                // R = F_c + (1 − F_c)² F_m / (1 − F_c F_m), the sum of that geometric series.
                // No absorption in the coat (pbrt's default albedo 0 and a thin layer).
                let n = self.index_of_refraction(p, "interface.eta", at)?.unwrap_or(1.5).max(1e-3);
                let f_c = ((n - 1.0) / (n + 1.0)).powi(2);
                let f_m = self.conductor_reflectance(p, "conductor.", n)?;
                let r = f_m.map(|m| f_c + (1.0 - f_c).powi(2) * m / (1.0 - f_c * m).max(1e-6));
                let _ = (
                    p.float("thickness", 0.01),
                    p.float("g", 0.0),
                    p.int("maxdepth", 10),
                    p.int("nsamples", 1),
                );
                let _ = p.colour_value("albedo");
                let _ = self.roughness(p, "interface.", 0.0, at)?;
                let (exponent, roughness) = self.roughness(p, "conductor.", 0.0, at)?;
                self.warn(
                    "coatedconductor",
                    at,
                    "coatedconductor is approximated: a mirror of the coat and metal's combined normal-incidence \
                     reflectance, with the metal's roughness as its highlight"
                        .into(),
                );
                Material {
                    diffuse: Texture::Constant(Vec3::ZERO),
                    specular: r,
                    exponent,
                    roughness,
                    mirror: r,
                    mirror_fresnel: MirrorFresnel::Schlick,
                    ..base
                }
            }
            "dielectric" | "thindielectric" => {
                let eta = self.index_of_refraction(p, "eta", at)?.unwrap_or(1.5);
                let (exponent, roughness) = self.roughness(p, "", 0.01, at)?;
                if kind == "thindielectric" {
                    self.warn("thindielectric", at, "thindielectric is rendered as a dielectric".into());
                }
                Material {
                    diffuse: Texture::Constant(Vec3::ZERO),
                    specular: Vec3::ONE,
                    exponent,
                    roughness,
                    dielectric: Some(Dielectric {
                        ior: eta.max(1e-3),
                        transmit: Vec3::ONE,
                        absorption: Vec3::ZERO,
                    }),
                    ..base
                }
            }
            "coateddiffuse" => {
                let eta = self.index_of_refraction(p, "interface.eta", at)?.unwrap_or(1.5).max(1e-3);
                let _ = p.float("thickness", 0.01);
                let f0 = ((eta - 1.0) / (eta + 1.0)).powi(2);
                let (exponent, roughness) = self.roughness(p, "", 0.02, at)?;
                Material {
                    diffuse: self.colour_or_texture(p, "reflectance", Vec3::splat(0.5), at)?,
                    specular: Vec3::splat(f0 * 4.0),
                    exponent,
                    roughness,
                    mirror: Vec3::splat(f0),
                    mirror_fresnel: MirrorFresnel::Schlick,
                    ..base
                }
            }
            "mix" => {
                let names = p.strings("materials").map(<[String]>::to_vec).unwrap_or_default();
                let [first, second] = names.as_slice() else {
                    return Err(FormatError::at(
                        at.clone(),
                        format!("mix: \"materials\" must name two materials, found {}", names.len()),
                    ));
                };
                let id = |n: &String| {
                    self.named_materials.get(n).copied().ok_or_else(|| {
                        FormatError::at(at.clone(), format!("mix: no material named \"{n}\" has been made"))
                    })
                };
                let materials = [id(first)?, id(second)?];
                let amount = self.float_or_texture(p, "amount", 0.5, at)?;
                Material { mix: Some(Mix { materials, amount }), ..base }
            }
            // No surface (see `Reader::no_surface`: their shapes are not added); the
            // material stays for a shape that still needs one, one that emits light.
            "" | "interface" => Material {
                diffuse: Texture::Constant(Vec3::ZERO),
                dielectric: Some(Dielectric { ior: 1.0, transmit: Vec3::ONE, absorption: Vec3::ZERO }),
                ..base
            },
            other => {
                p.use_all();
                self.warn(
                    &format!("material {other}"),
                    at,
                    format!("material \"{other}\" is not supported; using a grey diffuse material"),
                );
                Material { diffuse: Texture::Constant(Vec3::splat(0.5)), ..base }
            }
        };
        // Every pbrt-v4 material but `mix` (whose chosen material's counts) takes a
        // `displacement` (a float or a float texture): a bump map. A constant one has no
        // gradient, so it changes nothing and is left out.
        let bump = match kind {
            "mix" => None,
            _ => match self.float_or_texture(p, "displacement", 0.0, at)? {
                Texture::Constant(_) => None,
                t => Some(t),
            },
        };
        // Every material but `mix` also takes a tangent-space `normalmap` image, resolved
        // as textures' filenames are, read without sRGB decoding (pbrt-v4 reads it with
        // `ColorEncoding::Linear`); it wins over a displacement, as in pbrt-v4's `GetBSDF`.
        let normal_map = match (kind, p.string("normalmap")) {
            ("mix", _) | (_, None) => None,
            (_, Some(f)) => {
                let file = self.base.join(f);
                let image = self
                    .images
                    .get_linear(&file)
                    .map_err(|e| FormatError::at(at.clone(), format!("Material normalmap: {e}")))?;
                if bump.is_some() {
                    self.warn(
                        "normalmap and displacement",
                        at,
                        "material with both \"displacement\" and \"normalmap\": the displacement is not applied (as in pbrt-v4)".into(),
                    );
                }
                Some(NormalMap::new(image))
            }
        };
        let m = Material { bump, normal_map, ..m };
        for q in p.list.iter().filter(|q| q.name == "type") {
            q.used.set(true);
        }
        m.validate().map_err(|e| FormatError::at(at.clone(), e.to_string()))?;
        Ok(m)
    }
}

#[cfg(test)]
mod tests {
    use crate::pbrt::{load_pbrt, parse_pbrt};
    use glam::Vec3;
    use std::path::Path;
    use whitted_render::{Material, MaterialId, Mix, Texture};

    fn last_material(text: &str) -> (Material, Vec<String>) {
        let loaded = parse_pbrt(text, Path::new("t.pbrt")).unwrap();
        let warnings = loaded.warnings.0.iter().map(ToString::to_string).collect();
        (loaded.builder.materials().last().unwrap().clone(), warnings)
    }

    fn close(a: Vec3, b: Vec3, tolerance: f32) -> bool {
        (a - b).abs().max_element() < tolerance
    }

    #[test]
    fn named_metal_spectra_give_their_metals_colours() {
        let (gold, w) = last_material(
            "Material \"conductor\" \"spectrum eta\" \"metal-Au-eta\" \"spectrum k\" \"metal-Au-k\"",
        );
        assert!(w.is_empty(), "{w:?}");
        assert!(close(gold.mirror, Vec3::new(1.0, 0.78, 0.34), 0.04), "{}", gold.mirror);
        // pbrt-v4's default conductor is copper's measured spectra.
        let (copper, _) = last_material("Material \"conductor\"");
        assert!(close(copper.mirror, Vec3::new(0.955, 0.638, 0.538), 0.01), "{}", copper.mirror);
        // RGB η and k still give F₀ per channel.
        let (rgb, _) = last_material("Material \"conductor\" \"rgb eta\" [1 1 1] \"rgb k\" [0 0 0]");
        assert_eq!(rgb.mirror, Vec3::ZERO);
        // A named spectrum mixed with an RGB value: the spectrum's colour per channel.
        let (mixed, _) =
            last_material("Material \"conductor\" \"spectrum eta\" \"metal-Ag-eta\" \"rgb k\" [4 4 4]");
        assert!(mixed.mirror.min_element() > 0.8, "{}", mixed.mirror);
    }

    #[test]
    fn spectra_as_pairs_reflect_their_colour_and_bad_ones_are_located_errors() {
        let (m, _) = last_material("Material \"diffuse\" \"spectrum reflectance\" [300 0.3 800 0.3]");
        assert!(
            matches!(m.diffuse, Texture::Constant(c) if close(c, Vec3::splat(0.3), 1e-3)),
            "{:?}",
            m.diffuse
        );
        // More reflectance at long wavelengths is red.
        let (red, _) =
            last_material("Material \"diffuse\" \"spectrum reflectance\" [400 0 550 0 650 0.9 800 0.9]");
        let Texture::Constant(c) = red.diffuse else { panic!() };
        assert!(c.x > 0.5 && c.z < 0.05, "{c}");
        for (text, expected) in [
            (
                "Material \"diffuse\"\n  \"spectrum reflectance\" [500 1 400 1]",
                "t.pbrt:2:3: spectrum \"reflectance\": the spectrum's wavelengths must increase",
            ),
            (
                "Material \"diffuse\" \"spectrum reflectance\" [500 1 600]",
                "t.pbrt:1:20: spectrum \"reflectance\": (wavelength, value) pairs need an even count of numbers, found 3",
            ),
            ("Material \"conductor\" \"spectrum eta\" \"metal-Xx-eta\"", "neither a named spectrum"),
        ] {
            let e = parse_pbrt(text, Path::new("t.pbrt")).unwrap_err().to_string();
            assert!(e.contains(expected), "{text}: {e}");
        }
    }

    #[test]
    fn named_glasses_keep_their_index_at_550_nm_with_one_note() {
        let loaded = parse_pbrt(
            "Material \"dielectric\" \"spectrum eta\" \"glass-BK7\"\n\
             Material \"dielectric\" \"spectrum eta\" \"glass-F11\"\n\
             Material \"dielectric\" \"float eta\" 1.33\n",
            Path::new("t.pbrt"),
        )
        .unwrap();
        let iors: Vec<f32> =
            loaded.builder.materials()[1..].iter().map(|m| m.dielectric.unwrap().ior).collect();
        assert!(
            (iors[0] - 1.5185).abs() < 5e-4 && (iors[1] - 1.7919).abs() < 5e-3 && iors[2] == 1.33,
            "{iors:?}"
        );
        let notes: Vec<String> = loaded.warnings.0.iter().map(ToString::to_string).collect();
        assert_eq!(notes.len(), 1, "{notes:?}");
        assert!(
            notes[0].starts_with("t.pbrt:1:1:") && notes[0].contains("dispersion is dropped"),
            "{notes:?}"
        );
    }

    #[test]
    fn normalmaps_are_read_linear_from_the_main_files_folder_and_a_missing_one_is_located() {
        let root = std::env::temp_dir().join(format!("whitted-pbrt-normalmap-{}", std::process::id()));
        std::fs::create_dir_all(root.join("textures")).unwrap();
        std::fs::create_dir_all(root.join("scene")).unwrap();
        // One texel tilted toward +x: (0.6, 0, 0.8) as 8-bit RGB, (n + 1)/2 · 255.
        let texel = [204u8, 128, 230];
        image::RgbImage::from_raw(1, 1, texel.to_vec()).unwrap().save(root.join("textures/n.png")).unwrap();
        std::fs::write(
            root.join("scene/materials.pbrt"),
            "Material \"coateddiffuse\" \"string normalmap\" \"textures/n.png\"\n",
        )
        .unwrap();
        let main = root.join("main.pbrt");
        std::fs::write(&main, "Include \"scene/materials.pbrt\"\n").unwrap();
        let loaded = load_pbrt(&main).unwrap();
        assert!(loaded.warnings.0.is_empty(), "{:?}", loaded.warnings.0);
        let m = loaded.builder.materials().last().unwrap();
        let map = m.normal_map.as_ref().expect("a normal map");
        // Linear: 128/255, not the sRGB decoding's 0.216.
        let want = Vec3::from(texel.map(|c| f32::from(c) / 255.0));
        assert!(close(map.image.texels()[0], want, 1e-6), "{:?}", map.image.texels());
        assert_eq!(map.scale, 1.0);
        // Any material kind takes one.
        std::fs::write(&main, "Material \"conductor\" \"string normalmap\" \"textures/n.png\"\n").unwrap();
        assert!(load_pbrt(&main).unwrap().builder.materials().last().unwrap().normal_map.is_some());
        // With a displacement too, the normal map wins, with a warning.
        std::fs::write(
            &main,
            "Texture \"h\" \"float\" \"checkerboard\"\nMaterial \"diffuse\" \"texture displacement\" \"h\" \"string normalmap\" \"textures/n.png\"\n",
        )
        .unwrap();
        let loaded = load_pbrt(&main).unwrap();
        let w: Vec<String> = loaded.warnings.0.iter().map(ToString::to_string).collect();
        assert!(
            w.iter().any(|w| w.contains("main.pbrt:2:1") && w.contains("displacement is not applied")),
            "{w:?}"
        );
        // A missing file: an error at the statement.
        std::fs::write(
            &main,
            "WorldBegin\nMaterial \"diffuse\" \"string normalmap\" \"textures/none.png\"\n",
        )
        .unwrap();
        let e = load_pbrt(&main).unwrap_err().to_string();
        assert!(e.contains("main.pbrt:2:1") && e.contains("normalmap") && e.contains("none.png"), "{e}");
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn spd_files_are_resolved_against_the_main_files_folder() {
        let root = std::env::temp_dir().join(format!("whitted-pbrt-spd-{}", std::process::id()));
        std::fs::create_dir_all(root.join("spds")).unwrap();
        std::fs::create_dir_all(root.join("scene")).unwrap();
        std::fs::write(root.join("spds/grey.spd"), "# a flat reflectance\n360 0.25\n830 0.25\n").unwrap();
        std::fs::write(
            root.join("scene/materials.pbrt"),
            "Material \"diffuse\" \"spectrum reflectance\" \"spds/grey.spd\"\n",
        )
        .unwrap();
        let main = root.join("main.pbrt");
        std::fs::write(&main, "Include \"scene/materials.pbrt\"\n").unwrap();
        let loaded = load_pbrt(&main).unwrap();
        let m = loaded.builder.materials().last().unwrap();
        assert!(
            matches!(m.diffuse, Texture::Constant(c) if close(c, Vec3::splat(0.25), 1e-3)),
            "{:?}",
            m.diffuse
        );
        std::fs::write(root.join("spds/bad.spd"), "400 1\n500 one\n").unwrap();
        std::fs::write(&main, "Material \"diffuse\" \"spectrum reflectance\" \"spds/bad.spd\"\n").unwrap();
        let e = load_pbrt(&main).unwrap_err().to_string();
        assert!(e.contains("bad.spd") && e.contains("line 2"), "{e}");
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn a_coated_conductor_adds_the_coats_reflection() {
        // A perfect reflector under the coat reflects everything; a black one the coat's 4 %.
        for (r, expected) in [(1.0, 1.0), (0.0, 0.04)] {
            let (m, w) = last_material(&format!(
                "Material \"coatedconductor\" \"rgb conductor.reflectance\" [{r} {r} {r}] \"float interface.roughness\" 0"
            ));
            assert!(close(m.mirror, Vec3::splat(expected), 1e-5), "{r}: {}", m.mirror);
            assert!(w.iter().any(|w| w.contains("approximated")), "{w:?}");
            assert!(!w.iter().any(|w| w.contains("not used")), "{w:?}");
        }
        // Gold under a coat of index 1.5: its F₀ seen from the coat is lower than in air
        // (most in the blue, where gold's η is largest), the coat's own 4 % adds to it; it
        // stays gold.
        let (coated, _) = last_material(
            "Material \"coatedconductor\" \"spectrum conductor.eta\" \"metal-Au-eta\" \"spectrum conductor.k\" \"metal-Au-k\"",
        );
        let (gold, _) = last_material(
            "Material \"conductor\" \"spectrum eta\" \"metal-Au-eta\" \"spectrum k\" \"metal-Au-k\"",
        );
        let c = coated.mirror;
        assert!(
            c.x > c.y && c.y > c.z && c.z > 0.04 && c.z < gold.mirror.z && c.x <= 1.02,
            "{c} against {}",
            gold.mirror
        );
    }

    #[test]
    fn mix_names_two_materials_and_takes_a_float_or_a_float_texture() {
        let text = "MakeNamedMaterial \"red\" \"string type\" \"diffuse\" \"rgb reflectance\" [1 0 0]\n\
                    MakeNamedMaterial \"blue\" \"string type\" \"diffuse\" \"rgb reflectance\" [0 0 1]\n\
                    Texture \"amt\" \"float\" \"checkerboard\" \"float tex1\" 0 \"float tex2\" 1 \"float uscale\" 4 \"float vscale\" 4\n\
                    Texture \"half\" \"float\" \"scale\" \"texture tex\" \"amt\" \"float scale\" 0.5\n\
                    Material \"mix\" \"string materials\" [\"red\" \"blue\"] \"float amount\" 0.3\n\
                    Material \"mix\" \"string materials\" [\"red\" \"blue\"] \"texture amount\" \"half\"\n\
                    Material \"mix\" \"string materials\" [\"red\" \"blue\"]\n";
        let loaded = parse_pbrt(text, Path::new("t.pbrt")).unwrap();
        assert!(loaded.warnings.0.is_empty(), "{:?}", loaded.warnings.0);
        let m = loaded.builder.materials();
        let mixes: Vec<&Mix> = m.iter().filter_map(|m| m.mix.as_ref()).collect();
        assert_eq!(mixes.len(), 3);
        assert_eq!(mixes[0].materials, [MaterialId(1), MaterialId(2)]);
        assert_eq!(mixes[0].amount, Texture::Constant(Vec3::splat(0.3)));
        // The float checkerboard, scaled by the float `scale` texture.
        assert!(
            matches!(mixes[1].amount, Texture::Checker { even, odd, scale, .. } if even == Vec3::ZERO && odd == Vec3::splat(0.5) && scale == 4.0),
            "{:?}",
            mixes[1].amount
        );
        // pbrt's default amount is 0.5.
        assert_eq!(mixes[2].amount, Texture::Constant(Vec3::splat(0.5)));
        for (text, expected) in [
            (
                "Material \"mix\" \"string materials\" [\"a\"]",
                "t.pbrt:1:1: mix: \"materials\" must name two materials, found 1",
            ),
            ("Material \"mix\" \"string materials\" [\"a\" \"b\"]", "no material named \"a\""),
        ] {
            let e = parse_pbrt(text, Path::new("t.pbrt")).unwrap_err().to_string();
            assert!(e.contains(expected), "{e}");
        }
    }

    #[test]
    fn unused_parameters_of_materials_and_textures_are_warned_about_with_their_place() {
        let text = "Texture \"t\" \"spectrum\" \"constant\"\n  \"rgb value\" [1 1 1] \"float wobble\" 2\n\
                    Material \"diffuse\"\n  \"float sheen\" 1\n\
                    MakeNamedMaterial \"m\" \"string type\" \"conductor\" \"rgb tint\" [1 1 1]\n\
                    Material \"diffuse\" \"texture roughness\" \"t\"\n";
        let loaded = parse_pbrt(text, Path::new("t.pbrt")).unwrap();
        let w: Vec<String> = loaded.warnings.0.iter().map(ToString::to_string).collect();
        for expected in [
            "t.pbrt:2:23: Texture: parameter \"float wobble\" is not used",
            "t.pbrt:4:3: Material: parameter \"float sheen\" is not used",
            "t.pbrt:5:49: MakeNamedMaterial: parameter \"rgb tint\" is not used",
            "t.pbrt:6:20: Material: parameter \"texture roughness\" is not used",
        ] {
            assert!(w.iter().any(|w| w == expected), "{expected} not in {w:?}");
        }
    }
}
