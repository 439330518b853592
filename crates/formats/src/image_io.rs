//! Image output (PNG, OpenEXR, PFM, chosen by extension) and texture input.

use crate::error::FormatError;
use glam::Vec3;
use std::io::Write;
use std::path::Path;
use whitted_render::Image;

/// The image file formats whitted writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    /// 8-bit sRGB PNG: exposure applied, clamped to [0, 1].
    Png,
    /// OpenEXR, 32-bit float linear RGB.
    Exr,
    /// Portable Float Map: 32-bit float linear RGB, little-endian, rows bottom to top.
    Pfm,
}

impl ImageFormat {
    /// The format named by `path`'s extension.
    ///
    /// # Errors
    /// An extension other than `.png`, `.exr` or `.pfm`.
    pub fn from_path(path: &Path) -> Result<Self, FormatError> {
        match path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).as_deref() {
            Some("png") => Ok(Self::Png),
            Some("exr") => Ok(Self::Exr),
            Some("pfm") => Ok(Self::Pfm),
            _ => Err(FormatError::invalid(
                path,
                "unknown image format (expected a .png, .exr or .pfm file name)",
            )),
        }
    }
}

/// The sRGB transfer function of a linear value in [0, 1] (IEC 61966-2-1:1999, §5.2).
#[inline]
#[must_use]
pub fn linear_to_srgb(x: f32) -> f32 {
    if x <= 0.003_130_8 { 12.92 * x } else { 1.055 * x.powf(1.0 / 2.4) - 0.055 }
}

/// The inverse sRGB transfer function (IEC 61966-2-1:1999, §5.2).
#[inline]
#[must_use]
pub fn srgb_to_linear(x: f32) -> f32 {
    if x <= 0.040_45 { x / 12.92 } else { ((x + 0.055) / 1.055).powf(2.4) }
}

/// The 8-bit code of a linear value in [0, 1]: the transfer function, scaled and rounded.
#[inline]
fn srgb8_code(v: f32) -> u8 {
    (linear_to_srgb(v) * 255.0 + 0.5) as u8
}

/// Mantissa bits of a value that pick its bucket in [`Srgb8Table`].
const BUCKET_BITS: u32 = 8;

/// The 8-bit codes by table: for k = 1 ..= 255 the least linear value in [0, 1] whose code
/// is k or more (`thresholds[k]`), and the code at the start of each bucket of the floats
/// from `thresholds[1]` to 1 (a bucket: the values that share their exponent and first
/// `BUCKET_BITS` mantissa bits). Every bucket holds at most one threshold (checked as the
/// table is made), so the code of v is its bucket's, plus one if v reaches the next
/// threshold. The code is non-decreasing in the value (`linear_to_srgb` is monotonic, and
/// so are its rounded `f32` steps; the tests check every threshold's neighbours and a
/// stride through all of [0, 1]), so this is the transfer function's code to the bit.
struct Srgb8Table {
    thresholds: [f32; 257],
    first_bucket: u32,
    codes: Vec<u8>,
}

fn srgb8_table() -> &'static Srgb8Table {
    static TABLE: std::sync::OnceLock<Srgb8Table> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        // Above 1 nothing is reached: the values are clamped to [0, 1].
        let mut thresholds = [f32::INFINITY; 257];
        thresholds[0] = 0.0;
        for (k, slot) in thresholds.iter_mut().enumerate().take(256).skip(1) {
            // The least bit pattern in [0, 1.0] whose value has a code of k or more.
            let (mut lo, mut hi) = (0u32, 1.0f32.to_bits());
            while lo < hi {
                let mid = lo + (hi - lo) / 2;
                if usize::from(srgb8_code(f32::from_bits(mid))) >= k { hi = mid } else { lo = mid + 1 }
            }
            *slot = f32::from_bits(lo);
        }
        let shift = 23 - BUCKET_BITS;
        let first_bucket = thresholds[1].to_bits() >> shift;
        let codes = (first_bucket..=1.0f32.to_bits() >> shift)
            .map(|bucket| {
                let start = f32::from_bits(bucket << shift);
                let end = f32::from_bits(((bucket + 1) << shift) - 1).min(1.0);
                let code = srgb8_code(start);
                debug_assert!(
                    u16::from(srgb8_code(end)) <= u16::from(code) + 1,
                    "two thresholds in one bucket"
                );
                code
            })
            .collect();
        Srgb8Table { thresholds, first_bucket, codes }
    })
}

/// A linear value as an 8-bit sRGB code: scaled by `gain`, clamped, encoded, rounded. By
/// table (`Srgb8Table`): one lookup and one comparison, the same code as the transfer
/// function's (a `powf` per channel), to the bit.
#[inline]
#[must_use]
pub fn to_srgb8(x: f32, gain: f32) -> u8 {
    srgb8_by_table(srgb8_table(), x, gain)
}

/// [`to_srgb8`] with the table in hand (fetched once per image, not once per channel).
#[inline]
fn srgb8_by_table(t: &Srgb8Table, x: f32, gain: f32) -> u8 {
    let v = (x * gain).clamp(0.0, 1.0);
    let v = if v.is_nan() { 0.0 } else { v };
    let Some(bucket) = (v.to_bits() >> (23 - BUCKET_BITS)).checked_sub(t.first_bucket) else { return 0 };
    let code = t.codes.get(bucket as usize).copied().unwrap_or(255);
    code + u8::from(v >= t.thresholds[usize::from(code) + 1])
}

/// The 8-bit sRGB bytes (RGB, row by row from the top) of linear `pixels` with an exposure
/// of `exposure` stops (a gain of 2^exposure).
#[must_use]
pub fn srgb8_bytes(pixels: &[Vec3], exposure: f32) -> Vec<u8> {
    let (gain, t) = (exposure.exp2(), srgb8_table());
    let mut bytes = Vec::with_capacity(3 * pixels.len());
    for p in pixels {
        bytes.extend([p.x, p.y, p.z].map(|c| srgb8_by_table(t, c, gain)));
    }
    bytes
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> FormatError {
    FormatError::Io { path: path.to_path_buf(), message: e.to_string() }
}

/// Writes `width × height` linear RGB `pixels` (row by row from the top) to `path`, in
/// the format its extension names. `exposure` (stops) applies to PNG only: the float
/// formats keep the linear values.
///
/// # Errors
/// An unknown extension, a pixel count that does not match, or a failed write.
pub fn write_image(
    path: &Path,
    width: u32,
    height: u32,
    pixels: &[Vec3],
    exposure: f32,
) -> Result<(), FormatError> {
    let format = ImageFormat::from_path(path)?;
    if pixels.len() != width as usize * height as usize {
        return Err(FormatError::invalid(
            path,
            format!("{} pixels for a {width}x{height} image", pixels.len()),
        ));
    }
    match format {
        ImageFormat::Png => write_png_rgb8(path, width, height, &srgb8_bytes(pixels, exposure)),
        ImageFormat::Exr => {
            let w = width as usize;
            exr::prelude::write_rgb_file(path, w, height as usize, |x, y| {
                let p = pixels[y * w + x];
                (p.x, p.y, p.z)
            })
            .map_err(|e| io_err(path, e))
        }
        ImageFormat::Pfm => {
            let mut f =
                std::io::BufWriter::new(std::fs::File::create(path).map_err(|e| FormatError::io(path, &e))?);
            write_pfm(&mut f, width, height, pixels).map_err(|e| FormatError::io(path, &e))
        }
    }
}

/// Writes the rendered rectangle `info.crop` of the full image `info.full`: an EXR with
/// the full display window and the crop as its data window, `info` in its header; a PNG
/// or PFM of the crop alone, with `info` in the sidecar `name.crop.json` when it is a
/// crop (a stale sidecar of an earlier crop at the same name is removed when it is not).
///
/// # Errors
/// As [`write_image`], or the sidecar cannot be written or removed.
pub fn write_placed_image(
    path: &Path,
    info: &crate::crop_info::CropInfo,
    pixels: &[Vec3],
    exposure: f32,
) -> Result<(), FormatError> {
    let (w, h) = (info.crop.width(), info.crop.height());
    if ImageFormat::from_path(path)? == ImageFormat::Exr {
        if pixels.len() != w as usize * h as usize {
            return Err(FormatError::invalid(path, format!("{} pixels for a {w}x{h} image", pixels.len())));
        }
        let channel = |name: &str, c: usize| {
            exr::prelude::AnyChannel::new(
                name,
                exr::prelude::FlatSamples::F32(pixels.iter().map(|p| p[c]).collect()),
            )
        };
        let channels = vec![channel("R", 0), channel("G", 1), channel("B", 2)];
        return crate::exr_window::write_exr(path, info, channels);
    }
    write_image(path, w, h, pixels, exposure)?;
    place_sidecar(path, info)
}

/// Writes `info` beside the PNG or PFM at `path` if it is a crop, else removes a stale
/// sidecar there.
///
/// # Errors
/// The sidecar cannot be written or removed.
pub fn place_sidecar(path: &Path, info: &crate::crop_info::CropInfo) -> Result<(), FormatError> {
    let full = whitted_render::CropWindow { x0: 0, y0: 0, x1: info.full.0, y1: info.full.1 };
    if info.crop != full {
        return crate::crop_info::write_sidecar(path, info);
    }
    let sidecar = crate::crop_info::sidecar_path(path);
    match std::fs::remove_file(&sidecar) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(FormatError::io(&sidecar, &e)),
        _ => Ok(()),
    }
}

/// Writes 8-bit sRGB `bytes` (RGB, row by row from the top) as a PNG, as [`write_image`]
/// encodes them.
///
/// # Errors
/// A byte count that does not match, or a failed write.
pub fn write_png_rgb8(path: &Path, width: u32, height: u32, bytes: &[u8]) -> Result<(), FormatError> {
    if bytes.len() != 3 * width as usize * height as usize {
        return Err(FormatError::invalid(
            path,
            format!("{} bytes for a {width}x{height} RGB image", bytes.len()),
        ));
    }
    image::save_buffer(path, bytes, width, height, image::ExtendedColorType::Rgb8)
        .map_err(|e| io_err(path, e))
}

/// Copies the `crop`-sized `src` of a part (`per` values a pixel, row by row from the
/// top) into its place in the `width`-wide `dst`.
///
/// # Panics
/// `src` or `dst` is too short for the rectangle (the caller checked the sizes).
pub fn place_pixels<T: Copy>(
    dst: &mut [T],
    width: u32,
    crop: whitted_render::CropWindow,
    src: &[T],
    per: usize,
) {
    let (cw, w) = (crop.width() as usize * per, width as usize * per);
    for (row, line) in src.chunks_exact(cw).enumerate() {
        let start = (crop.y0 as usize + row) * w + crop.x0 as usize * per;
        dst[start..start + cw].copy_from_slice(line);
    }
}

/// PFM: "PF", the size, a negative scale for little-endian, then float RGB rows from the
/// bottom of the image to the top (the format's definition; Debevec's HDRShop notes).
fn write_pfm(out: &mut impl Write, width: u32, height: u32, pixels: &[Vec3]) -> std::io::Result<()> {
    write!(out, "PF\n{width} {height}\n-1.0\n")?;
    for row in pixels.chunks(width as usize).rev() {
        for p in row {
            for c in [p.x, p.y, p.z] {
                out.write_all(&c.to_le_bytes())?;
            }
        }
    }
    out.flush()
}

/// Reads a PFM file written by [`write_image`] (or any little- or big-endian RGB PFM),
/// returning width, height and pixels row by row from the top.
///
/// # Errors
/// A malformed header or too few bytes.
pub fn read_pfm(path: &Path) -> Result<(u32, u32, Vec<Vec3>), FormatError> {
    let bytes = std::fs::read(path).map_err(|e| FormatError::io(path, &e))?;
    let bad = |m: &str| FormatError::invalid(path, m);
    let mut fields = Vec::new();
    let mut pos = 0;
    while fields.len() < 4 {
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        if start == pos {
            return Err(bad("truncated PFM header"));
        }
        fields.push(String::from_utf8_lossy(&bytes[start..pos]).into_owned());
    }
    pos += 1;
    if fields[0] != "PF" {
        return Err(bad("not an RGB PFM file (expected \"PF\")"));
    }
    let w: u32 = fields[1].parse().map_err(|_| bad("bad PFM width"))?;
    let h: u32 = fields[2].parse().map_err(|_| bad("bad PFM height"))?;
    let scale: f32 = fields[3].parse().map_err(|_| bad("bad PFM scale"))?;
    let n = w as usize * h as usize;
    let data = bytes.get(pos..).unwrap_or(&[]);
    if data.len() < n * 12 {
        return Err(bad("PFM file holds fewer pixels than its header says"));
    }
    let value = |i: usize| {
        let b = [data[4 * i], data[4 * i + 1], data[4 * i + 2], data[4 * i + 3]];
        if scale < 0.0 { f32::from_le_bytes(b) } else { f32::from_be_bytes(b) }
    };
    let mut pixels = vec![Vec3::ZERO; n];
    for y in 0..h as usize {
        let src_row = h as usize - 1 - y;
        for x in 0..w as usize {
            let i = (src_row * w as usize + x) * 3;
            pixels[y * w as usize + x] = Vec3::new(value(i), value(i + 1), value(i + 2));
        }
    }
    Ok((w, h, pixels))
}

/// Reads an image file (PNG or JPEG) as a linear-RGB texture, undoing the sRGB encoding.
///
/// # Errors
/// The file cannot be read or decoded, or is larger than the decoder's memory limit.
pub fn read_texture(path: &Path) -> Result<Image, FormatError> {
    read_encoded_texture(path, true)
}

/// Reads an image file (PNG or JPEG) whose values are data, not colours (a normal map:
/// pbrt-v4 reads it with `ColorEncoding::Linear`, glTF's `normalTexture` is linear): each
/// 8- or 16-bit value over its largest, without the sRGB decoding of [`read_texture`].
///
/// # Errors
/// As [`read_texture`].
pub fn read_linear_texture(path: &Path) -> Result<Image, FormatError> {
    read_encoded_texture(path, false)
}

fn read_encoded_texture(path: &Path, srgb: bool) -> Result<Image, FormatError> {
    let reader = image::ImageReader::open(path).map_err(|e| FormatError::io(path, &e))?;
    crate::io::note_input(path);
    let reader = reader.with_guessed_format().map_err(|e| FormatError::io(path, &e))?;
    let img = reader.decode().map_err(|e| FormatError::invalid(path, format!("cannot decode image: {e}")))?;
    let (w, h) = (img.width(), img.height());
    let texels: Vec<Vec3> = match img {
        image::DynamicImage::ImageRgb32F(_) | image::DynamicImage::ImageRgba32F(_) => {
            img.to_rgb32f().pixels().map(|p| Vec3::from(p.0)).collect()
        }
        _ => img
            .to_rgb16()
            .pixels()
            .map(|p| {
                Vec3::from(p.0.map(|c| {
                    let x = f32::from(c) / 65535.0;
                    if srgb { srgb_to_linear(x) } else { x }
                }))
            })
            .collect(),
    };
    Image::new(w, h, texels).ok_or_else(|| FormatError::invalid(path, "the image is empty"))
}

/// Reads an image of linear radiance: OpenEXR and PFM as their floats, other images (PNG,
/// JPEG) with their sRGB encoding undone (see [`read_texture`]).
///
/// # Errors
/// The file cannot be read or decoded, or is empty.
pub fn read_radiance(path: &Path) -> Result<Image, FormatError> {
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("pfm") => {
            let (w, h, px) = read_pfm(path)?;
            Image::new(w, h, px).ok_or_else(|| FormatError::invalid(path, "the image is empty"))
        }
        Some("exr") => {
            let img = exr::prelude::read_first_rgba_layer_from_file(
                path,
                |res, _| (res.width(), vec![Vec3::ZERO; res.width() * res.height()]),
                |(w, px): &mut (usize, Vec<Vec3>), pos, (r, g, b, _a): (f32, f32, f32, f32)| {
                    px[pos.y() * *w + pos.x()] = Vec3::new(r, g, b);
                },
            )
            .map_err(|e| FormatError::invalid(path, format!("cannot read OpenEXR: {e}")))?;
            let size = img.layer_data.size;
            let (_, px) = img.layer_data.channel_data.pixels;
            let (w, h) = (u32::try_from(size.width()), u32::try_from(size.height()));
            match (w, h) {
                (Ok(w), Ok(h)) => {
                    Image::new(w, h, px).ok_or_else(|| FormatError::invalid(path, "the image is empty"))
                }
                _ => Err(FormatError::invalid(path, "the image is too large")),
            }
        }
        _ => read_texture(path),
    }
}

/// Reads a PNG as 8-bit sRGB RGB bytes (for comparing renders with references).
///
/// # Errors
/// The file cannot be read or decoded.
pub fn read_png_rgb8(path: &Path) -> Result<(u32, u32, Vec<u8>), FormatError> {
    let img =
        image::open(path).map_err(|e| FormatError::invalid(path, format!("cannot decode image: {e}")))?;
    let rgb = img.to_rgb8();
    Ok((rgb.width(), rgb.height(), rgb.into_raw()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The thresholds' code is the transfer function's: at every threshold and its
    /// neighbours, and at a stride of the floats through [0, 1].
    #[test]
    fn the_srgb8_thresholds_give_the_transfer_functions_code() {
        let code = |v: f32| to_srgb8(v, 1.0);
        let t = &srgb8_table().thresholds;
        for (k, &v) in t.iter().enumerate().skip(1).take(255) {
            assert_eq!(usize::from(srgb8_code(v)), k, "threshold {k} at {v}");
            let below = f32::from_bits(v.to_bits() - 1);
            assert_eq!(usize::from(srgb8_code(below)), k - 1, "below threshold {k}");
            for b in v.to_bits().saturating_sub(3)..=v.to_bits() + 3 {
                let x = f32::from_bits(b).min(1.0);
                assert_eq!(code(x), srgb8_code(x), "{x}");
            }
        }
        let one = 1.0f32.to_bits();
        for b in (0..=one).step_by(257).chain([one]) {
            let x = f32::from_bits(b);
            assert_eq!(code(x), srgb8_code(x), "{x}");
        }
    }

    fn temp(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("whitted-img-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    fn gradient() -> Vec<Vec3> {
        (0..12).map(|i| Vec3::new(i as f32 / 11.0, 2.0 * i as f32, -0.5)).collect()
    }

    #[test]
    fn srgb_round_trips_and_has_known_values() {
        assert_eq!(to_srgb8(0.0, 1.0), 0);
        assert_eq!(to_srgb8(1.0, 1.0), 255);
        assert_eq!(to_srgb8(0.5, 1.0), 188);
        assert_eq!(to_srgb8(0.25, 2.0), 188, "one stop of exposure doubles");
        assert_eq!(to_srgb8(f32::NAN, 1.0), 0);
        assert_eq!(to_srgb8(-1.0, 1.0), 0);
        assert_eq!(to_srgb8(f32::INFINITY, 1.0), 255);
        for x in [0.0f32, 0.001, 0.2, 0.7, 1.0] {
            assert!((srgb_to_linear(linear_to_srgb(x)) - x).abs() < 1e-6);
        }
    }

    #[test]
    fn pfm_round_trips_bottom_row_first() {
        let p = temp("g.pfm");
        write_image(&p, 4, 3, &gradient(), 0.0).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert!(bytes.starts_with(b"PF\n4 3\n-1.0\n"));
        // The first stored pixel is the bottom-left one: index 8.
        let first = f32::from_le_bytes(bytes[12..16].try_into().unwrap());
        assert_eq!(first, gradient()[8].x);
        let (w, h, px) = read_pfm(&p).unwrap();
        assert_eq!((w, h), (4, 3));
        assert_eq!(px, gradient());
    }

    #[test]
    fn exr_keeps_linear_floats() {
        let p = temp("g.exr");
        write_image(&p, 4, 3, &gradient(), 0.0).unwrap();
        let img = exr::prelude::read_first_rgba_layer_from_file(
            &p,
            |res, _| vec![Vec3::ZERO; res.width() * res.height()],
            |px: &mut Vec<Vec3>, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
                px[pos.y() * 4 + pos.x()] = Vec3::new(r, g, b)
            },
        )
        .unwrap();
        assert_eq!(img.layer_data.channel_data.pixels, gradient());
    }

    #[test]
    fn png_is_srgb_and_clamped() {
        let p = temp("g.png");
        write_image(&p, 4, 3, &gradient(), 0.0).unwrap();
        let (w, h, bytes) = read_png_rgb8(&p).unwrap();
        assert_eq!((w, h), (4, 3));
        assert_eq!(&bytes[..3], &[0, 0, 0]);
        assert_eq!(&bytes[33..36], &[255, 255, 0]);
        let tex = read_texture(&p).unwrap();
        assert!((tex.bilinear(glam::Vec2::new(0.875, 1.0 / 6.0)).x - 1.0).abs() < 1e-3);
    }

    #[test]
    fn a_16_bit_png_keeps_its_16_bits_linear_and_srgb() {
        // 0.50001 in 16 bits is 32768/65535 = 0.5000076; 8 bits would give 128/255 = 0.50196.
        let x = 0.50001f32;
        let c = (x * 65535.0).round() as u16;
        let p = temp("n16.png");
        image::ImageBuffer::<image::Rgb<u16>, _>::from_raw(2, 1, vec![c, c, 65535, 0, 1, 65534])
            .unwrap()
            .save(&p)
            .unwrap();
        let linear = read_linear_texture(&p).unwrap();
        let t = linear.texels();
        assert!((t[0].x - x).abs() < 1e-5 && (t[0].y - x).abs() < 1e-5 && t[0].z == 1.0, "{t:?}");
        assert_eq!(t[1], Vec3::new(0.0, 1.0 / 65535.0, 65534.0 / 65535.0));
        let srgb = read_texture(&p).unwrap();
        assert!((srgb.texels()[0].x - srgb_to_linear(x)).abs() < 1e-5, "{:?}", srgb.texels());
    }

    #[test]
    fn parts_are_placed_row_by_row() {
        let mut dst = vec![0u8; 4 * 3];
        let crop = whitted_render::CropWindow { x0: 1, y0: 1, x1: 3, y1: 3 };
        place_pixels(&mut dst, 4, crop, &[1, 2, 3, 4], 1);
        assert_eq!(dst, [0, 0, 0, 0, 0, 1, 2, 0, 0, 3, 4, 0]);
    }

    #[test]
    fn unknown_extensions_and_sizes_are_refused() {
        assert!(
            write_image(&temp("a.bmp"), 1, 1, &[Vec3::ZERO], 0.0)
                .unwrap_err()
                .to_string()
                .contains(".png, .exr or .pfm")
        );
        assert!(write_image(&temp("a.png"), 2, 1, &[Vec3::ZERO], 0.0).is_err());
    }
}
