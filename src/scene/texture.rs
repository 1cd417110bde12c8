//! Textures: images (PNG/JPEG/TIFF via `image`, EXR via `exr`) and the procedural targets.
//!
//! Values are linear radiance, RGB `f32`. 8- and 16-bit images are decoded from sRGB to linear;
//! EXR and 32-bit float images are taken as linear. Lookup is bilinear with repeat wrapping;
//! `v` is up (OBJ convention), so image row 0 is at v = 1.
use super::target::{ResolutionChart, SiemensStar, StarTables, DEFAULT_FOOTPRINT_UV};
use crate::limits::{LimitError, Limits};
use glam::DVec2;
use std::path::{Path, PathBuf};

/// The first four bytes of every OpenEXR file.
const EXR_MAGIC: [u8; 4] = [0x76, 0x2f, 0x31, 0x01];

/// Errors reading a texture file.
#[derive(Debug, thiserror::Error)]
pub enum TextureError {
    /// The image crate could not read or decode the file.
    #[error("texture {path}: {reason}")]
    Decode {
        /// The file.
        path: PathBuf,
        /// Why it failed.
        reason: String,
    },
    /// The image is larger than the `texture-pixels` cap (checked from its header).
    #[error("texture {path}: {source}")]
    Limit {
        /// The file.
        path: PathBuf,
        /// Which cap, and how to raise it.
        source: LimitError,
    },
}

/// An RGB image texture in linear radiance.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageTexture {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Row-major pixels, row 0 at the top (v = 1).
    pub pixels: Vec<[f32; 3]>,
}

fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

impl ImageTexture {
    /// Reads a texture under the limits in force ([`crate::limits::current`]); `.exr` (or EXR
    /// content) with the `exr` crate, anything else with `image`.
    pub fn load(path: &Path) -> Result<Self, TextureError> {
        Self::load_with_limits(path, &crate::limits::current())
    }

    /// Reads a texture; its size is checked against the `texture-pixels` cap from the file's
    /// header, before the pixels are decoded.
    pub fn load_with_limits(path: &Path, limits: &Limits) -> Result<Self, TextureError> {
        let decode = |reason: String| TextureError::Decode {
            path: path.to_path_buf(),
            reason,
        };
        // Only regular files: a device such as /dev/zero would never end.
        let meta = std::fs::metadata(path).map_err(|e| decode(e.to_string()))?;
        if !meta.is_file() {
            return Err(decode("not a regular file".into()));
        }
        let bytes = std::fs::read(path).map_err(|e| decode(e.to_string()))?;
        let is_exr = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
        Self::from_bytes(&bytes, is_exr, path, limits)
    }

    /// Decodes a texture held in memory: EXR when `exr` is set or the bytes start with the EXR
    /// magic number, else whatever format `image` recognises. `path` names it in errors.
    pub fn from_bytes(
        bytes: &[u8],
        exr: bool,
        path: &Path,
        limits: &Limits,
    ) -> Result<Self, TextureError> {
        let err = |reason: String| TextureError::Decode {
            path: path.to_path_buf(),
            reason,
        };
        let limit_err = |source: LimitError| TextureError::Limit {
            path: path.to_path_buf(),
            source,
        };
        let what = || "texture size (width × height px)".to_string();
        let tex = if exr || bytes.starts_with(&EXR_MAGIC) {
            use exr::prelude::traits::*;
            let meta = exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(bytes), false)
                .map_err(|e| err(e.to_string()))?;
            for h in &meta.headers {
                let s = h.layer_size;
                limits
                    .check_texture(what, s.width() as u64, s.height() as u64)
                    .map_err(limit_err)?;
            }
            let img = exr::prelude::read()
                .no_deep_data()
                .largest_resolution_level()
                .rgba_channels(
                    |res, _| (res.width(), vec![[0.0f32; 3]; res.width() * res.height()]),
                    |(w, px): &mut (usize, Vec<[f32; 3]>),
                     pos,
                     (r, g, b, _a): (f32, f32, f32, f32)| {
                        px[pos.y() * *w + pos.x()] = [r, g, b];
                    },
                )
                .first_valid_layer()
                .all_attributes()
                .non_parallel()
                .from_buffered(std::io::Cursor::new(bytes))
                .map_err(|e| err(e.to_string()))?;
            let size = img.layer_data.size;
            Self {
                width: size.width(),
                height: size.height(),
                pixels: img.layer_data.channel_data.pixels.1,
            }
        } else {
            let reader = || {
                image::ImageReader::new(std::io::Cursor::new(bytes))
                    .with_guessed_format()
                    .map_err(|e| err(e.to_string()))
            };
            let (w, h) = reader()?
                .into_dimensions()
                .map_err(|e| err(e.to_string()))?;
            limits
                .check_texture(what, u64::from(w), u64::from(h))
                .map_err(limit_err)?;
            let mut reader = reader()?;
            // Room for the decoder's own buffer (up to RGBA f32) besides the header check.
            let mut image_limits = image::Limits::default();
            image_limits.max_alloc = Some(limits.texture_pixels.saturating_mul(16).max(1 << 20));
            reader.limits(image_limits);
            let img = reader.decode().map_err(|e| err(e.to_string()))?;
            let linear_input = matches!(
                img.color(),
                image::ColorType::Rgb32F | image::ColorType::Rgba32F
            );
            let rgb = img.to_rgb32f();
            let (w, h) = rgb.dimensions();
            let f = |c: f32| if linear_input { c } else { srgb_to_linear(c) };
            Self {
                width: w as usize,
                height: h as usize,
                pixels: rgb.pixels().map(|p| [f(p[0]), f(p[1]), f(p[2])]).collect(),
            }
        };
        if tex.width == 0 || tex.height == 0 {
            return Err(err("image is empty".into()));
        }
        if let Some(i) = tex
            .pixels
            .iter()
            .position(|p| !p.iter().all(|c| c.is_finite()))
        {
            return Err(err(format!("pixel {i} is not finite")));
        }
        Ok(tex)
    }

    fn texel(&self, x: i64, y: i64) -> [f32; 3] {
        let x = x.rem_euclid(self.width as i64) as usize;
        let y = y.rem_euclid(self.height as i64) as usize;
        self.pixels[y * self.width + x]
    }

    /// Bilinear lookup with repeat wrapping (texel centres at half-integer pixel coordinates).
    pub fn lookup(&self, uv: DVec2) -> [f32; 3] {
        let x = uv.x * self.width as f64 - 0.5;
        let y = (1.0 - uv.y) * self.height as f64 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let mut out = [0.0f32; 3];
        for (dx, dy, wgt) in [
            (0, 0, (1.0 - fx) * (1.0 - fy)),
            (1, 0, fx * (1.0 - fy)),
            (0, 1, (1.0 - fx) * fy),
            (1, 1, fx * fy),
        ] {
            let t = self.texel(x0 + dx, y0 + dy);
            for c in 0..3 {
                out[c] += wgt * t[c];
            }
        }
        out
    }
}

/// A Siemens star with its shading tables (no trigonometry per lookup; the values of
/// [`SiemensStar::radiance`] to rounding, see [`SiemensStar::bright_fraction_fast`]).
#[derive(Clone, Debug, PartialEq)]
pub struct StarTexture {
    /// The star.
    pub star: SiemensStar,
    tables: StarTables,
}

impl StarTexture {
    /// Tabulates `star`.
    pub fn new(star: SiemensStar) -> Self {
        Self {
            tables: star.tables(),
            star,
        }
    }

    /// Radiance at each of `uv` (box-filtered over `footprint_uv`), vectorised: the values of
    /// [`Texture::eval_filtered`], bit for bit. `out[i]` is for `uv[i]`; panics if the lengths
    /// differ.
    pub fn radiance_batch(&self, uv: &[DVec2], footprint_uv: f64, out: &mut [f32]) {
        assert_eq!(uv.len(), out.len(), "one output per point");
        let mut fraction = [0.0f64; 256];
        for (uv, out) in uv
            .chunks(fraction.len())
            .zip(out.chunks_mut(fraction.len()))
        {
            let fraction = &mut fraction[..uv.len()];
            self.star
                .bright_fraction_batch(uv, footprint_uv, &self.tables, fraction);
            for (o, &f) in out.iter_mut().zip(fraction.iter()) {
                *o = self.star.radiance_of_fraction(f);
            }
        }
    }
}

/// A texture: an image or a procedural target.
#[derive(Clone, Debug, PartialEq)]
pub enum Texture {
    /// An image file.
    Image(ImageTexture),
    /// A Siemens star (grey).
    SiemensStar(StarTexture),
    /// plenosim's resolution chart (grey).
    ResolutionChart(ResolutionChart),
}

impl Texture {
    /// Radiance at `uv` with the default footprint ([`DEFAULT_FOOTPRINT_UV`]) for procedural
    /// textures; images are looked up bilinearly.
    pub fn eval(&self, uv: DVec2) -> [f32; 3] {
        self.eval_filtered(uv, DEFAULT_FOOTPRINT_UV)
    }

    /// Radiance at `uv`, procedural textures box-filtered over a square of side `footprint_uv`.
    pub fn eval_filtered(&self, uv: DVec2, footprint_uv: f64) -> [f32; 3] {
        match self {
            Texture::Image(img) => img.lookup(uv),
            Texture::SiemensStar(s) => [s.star.radiance_fast(uv, footprint_uv, &s.tables); 3],
            Texture::ResolutionChart(c) => [c.radiance(uv, footprint_uv); 3],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_interpolates_between_texel_centres() {
        // 2×1 image: left black, right white; halfway between centres is 0.5.
        let t = ImageTexture {
            width: 2,
            height: 1,
            pixels: vec![[0.0; 3], [1.0; 3]],
        };
        assert_eq!(t.lookup(DVec2::new(0.25, 0.5)), [0.0; 3]);
        assert_eq!(t.lookup(DVec2::new(0.75, 0.5)), [1.0; 3]);
        assert!((t.lookup(DVec2::new(0.5, 0.5))[0] - 0.5).abs() < 1e-6);
    }

    #[test]
    fn png_and_exr_roundtrip() {
        let dir = tempfile::tempdir().unwrap();
        let png = dir.path().join("t.png");
        image::RgbImage::from_fn(4, 2, |x, _| image::Rgb([if x < 2 { 0 } else { 255 }, 0, 0]))
            .save(&png)
            .unwrap();
        let t = ImageTexture::load(&png).unwrap();
        assert_eq!((t.width, t.height), (4, 2));
        assert_eq!(t.pixels[3], [1.0, 0.0, 0.0]);
        let exr_path = dir.path().join("t.exr");
        exr::prelude::write_rgb_file(&exr_path, 3, 2, |x, y| (x as f32, y as f32 * 2.0, 0.25f32))
            .unwrap();
        let e = ImageTexture::load(&exr_path).unwrap();
        assert_eq!((e.width, e.height), (3, 2));
        assert_eq!(e.pixels[3 + 2], [2.0, 2.0, 0.25]);
        // /dev/zero as a texture is refused, not read forever.
        if Path::new("/dev/zero").exists() {
            let msg = ImageTexture::load(Path::new("/dev/zero"))
                .unwrap_err()
                .to_string();
            assert!(msg.contains("not a regular file"), "{msg}");
        }
        let bad = dir.path().join("bad.png");
        std::fs::write(&bad, b"not a png").unwrap();
        let msg = ImageTexture::load(&bad).unwrap_err().to_string();
        assert!(msg.contains("bad.png"), "{msg}");
    }

    #[test]
    fn sizes_over_the_cap_are_refused_from_the_header() {
        // A PNG whose header claims 100 000 × 100 000 px (with almost no data): refused before
        // any pixel buffer is allocated, naming the cap and how to raise it.
        let bytes = std::fs::read(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/data/fuzz-regressions/texture/header-claims-100000x100000.png"
        ))
        .unwrap();
        let msg =
            ImageTexture::from_bytes(&bytes, false, Path::new("huge.png"), &Limits::default())
                .unwrap_err()
                .to_string();
        assert!(
            msg.contains("huge.png")
                && msg.contains("10000000000 exceeds the texture-pixels cap of 268435456")
                && msg.contains("--limit texture-pixels=N")
                && msg.contains("PLENOSIM_MAX_TEXTURE_PIXELS"),
            "{msg}"
        );
        // EXR and PNG under a small cap.
        let small = Limits {
            texture_pixels: 5,
            ..Limits::default()
        };
        let mut png = std::io::Cursor::new(Vec::new());
        image::RgbImage::new(3, 2)
            .write_to(&mut png, image::ImageFormat::Png)
            .unwrap();
        let e = ImageTexture::from_bytes(png.get_ref(), false, Path::new("a.png"), &small);
        assert!(matches!(e, Err(TextureError::Limit { .. })), "{e:?}");
        let img = crate::render::Image::new(3, 2);
        let exr = crate::render::output::encode_exr(&img).unwrap();
        let e = ImageTexture::from_bytes(&exr, false, Path::new("a.exr"), &small);
        assert!(matches!(e, Err(TextureError::Limit { .. })), "{e:?}");
        let ok = Limits {
            texture_pixels: 6,
            ..Limits::default()
        };
        assert_eq!(
            ImageTexture::from_bytes(&exr, false, Path::new("a.exr"), &ok)
                .unwrap()
                .pixels
                .len(),
            6
        );
    }
}
