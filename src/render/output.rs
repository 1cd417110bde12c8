//! Image output: linear radiance as EXR (f32 RGB), a PNG preview, and a JSON sidecar with metadata.
//! Every file is written through [`crate::fsutil`] (a temporary name beside its target, synced, renamed
//! into place), so a crash or a full disk never leaves a truncated file under the final name.
use std::path::{Path, PathBuf};

use super::RenderError;

/// A linear RGB image, row-major, row 0 at the top.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Pixels, `width * height` RGB triples.
    pub pixels: Vec<[f32; 3]>,
}

impl Image {
    /// A black image.
    pub fn new(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            pixels: vec![[0.0; 3]; width * height],
        }
    }

    /// Pixel at (col, row).
    pub fn get(&self, col: usize, row: usize) -> [f32; 3] {
        self.pixels[row * self.width + col]
    }

    /// Mean of the three channels of every pixel (luminance proxy), row-major.
    pub fn mono(&self) -> Vec<f32> {
        self.pixels
            .iter()
            .map(|p| (p[0] + p[1] + p[2]) / 3.0)
            .collect()
    }
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> RenderError + '_ {
    move |e| RenderError::Io {
        path: path.to_path_buf(),
        source: e,
    }
}

/// Writes `bytes` to `path` atomically (see [`crate::fsutil::write_atomic`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), RenderError> {
    crate::fsutil::write_atomic(path, bytes).map_err(io_err(path))
}

/// Streams a file to `path` atomically (see [`crate::fsutil::write_atomic_with`]).
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut crate::fsutil::AtomicFile) -> std::io::Result<()>,
) -> Result<(), RenderError> {
    crate::fsutil::write_atomic_with(path, write).map_err(io_err(path))
}

/// Encodes an image as an uncompressed-free (ZIP) f32 RGB EXR in memory.
pub fn encode_exr(image: &Image) -> Result<Vec<u8>, RenderError> {
    let mut out = std::io::Cursor::new(Vec::new());
    encode_exr_to(image, &mut out).map_err(|e| RenderError::Encode {
        what: "EXR".into(),
        reason: e.to_string(),
    })?;
    Ok(out.into_inner())
}

/// Encodes an image as a ZIP-compressed f32 RGB EXR into `out` (which the encoder seeks back in):
/// layer `raw`, the bytes of `exr`'s image writer, written block by block (see
/// [`super::exr_blocks`]).
fn encode_exr_to(
    image: &Image,
    out: impl std::io::Write + std::io::Seek,
) -> Result<(), exr::error::Error> {
    super::exr_blocks::write_rgb_exr(image, out)
}

/// Reads an RGB(A) EXR into an [`Image`] (alpha ignored).
pub fn read_exr(path: &Path) -> Result<Image, RenderError> {
    let img = exr::prelude::read_first_rgba_layer_from_file(
        path,
        |res, _| Image::new(res.width(), res.height()),
        |img: &mut Image, pos: exr::prelude::Vec2<usize>, (r, g, b, _a): (f32, f32, f32, f32)| {
            let w = img.width;
            img.pixels[pos.y() * w + pos.x()] = [r, g, b];
        },
    )
    .map_err(|e| RenderError::Decode {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    Ok(img.layer_data.channel_data.pixels)
}

/// Encodes an 8-bit sRGB PNG preview, scaled so the 99.5th percentile maps to white.
pub fn encode_png_preview(image: &Image) -> Result<Vec<u8>, RenderError> {
    let mut lum: Vec<f32> = image.mono().into_iter().filter(|v| v.is_finite()).collect();
    // The 99.5th percentile by selection, not a full sort (the same value; sorting a 16 M-px
    // image's values took about a second).
    let at = (lum.len() as f64 * 0.995) as usize;
    let white = if at < lum.len() {
        *lum.select_nth_unstable_by(at, |a, b| a.total_cmp(b)).1
    } else {
        1.0
    }
    .max(1e-20);
    // x = v / white in [0, 1] → 8-bit sRGB code.
    let srgb = |x: f32| {
        let s = if x <= 0.003_130_8 {
            12.92 * x
        } else {
            1.055 * x.powf(1.0 / 2.4) - 0.055
        };
        (s * 255.0 + 0.5) as u8
    };
    // `srgb` is monotone in x, so it is a step function: `first[k]` is the smallest x > 0 (as f32
    // bits, which order positive floats) that maps to k or more, found by bisection on `srgb`
    // itself. A value then costs a few comparisons instead of a `powf`, for the same code (48 M
    // `powf` took about a second at 16 M px).
    let mut first = [0u32; 256];
    for (k, f) in first.iter_mut().enumerate().skip(1) {
        let (mut lo, mut hi) = (1u32, 1.0f32.to_bits());
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if usize::from(srgb(f32::from_bits(mid))) >= k {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        *f = lo;
    }
    let to_srgb = |v: f32| -> u8 {
        let x = (v / white).clamp(0.0, 1.0);
        if x > 0.0 {
            first[1..].partition_point(|&t| t <= x.to_bits()) as u8
        } else {
            srgb(x) // 0, −0 and NaN
        }
    };
    let mut buf = image::RgbImage::new(image.width as u32, image.height as u32);
    for (dst, src) in buf.pixels_mut().zip(&image.pixels) {
        *dst = image::Rgb([to_srgb(src[0]), to_srgb(src[1]), to_srgb(src[2])]);
    }
    // fdeflate (`Fast`) with adaptive filters, named here rather than left to the `image` crate's
    // default (which is the same today: the bytes did not change).
    let mut out = Vec::new();
    use image::ImageEncoder;
    image::codecs::png::PngEncoder::new_with_quality(
        &mut out,
        image::codecs::png::CompressionType::Fast,
        image::codecs::png::FilterType::Adaptive,
    )
    .write_image(
        buf.as_raw(),
        buf.width(),
        buf.height(),
        image::ExtendedColorType::Rgb8,
    )
    .map_err(|e| RenderError::Encode {
        what: "PNG".into(),
        reason: e.to_string(),
    })?;
    Ok(out)
}

/// Writes `raw.exr`, its PNG preview (`raw.png`) and metadata sidecar (`raw.exr.json`), each atomically.
/// The EXR is renamed into place last, so its presence means the set is complete. The EXR is
/// streamed to its file, not encoded in memory first.
pub fn write_outputs(
    image: &Image,
    exr_path: &Path,
    metadata: &serde_json::Value,
) -> Result<(), RenderError> {
    let png = encode_png_preview(image)?;
    write_atomic(&exr_path.with_extension("png"), &png)?;
    write_exr_with_sidecar(image, exr_path, metadata)
}

/// Writes the EXR and its sidecar (no PNG preview: what a shard of a render writes), each
/// atomically, the EXR last.
pub fn write_exr_with_sidecar(
    image: &Image,
    exr_path: &Path,
    metadata: &serde_json::Value,
) -> Result<(), RenderError> {
    let json = serde_json::to_vec_pretty(metadata).expect("metadata serialises");
    write_atomic(&sidecar_path(exr_path), &json)?;
    write_atomic_with(exr_path, |f| {
        encode_exr_to(image, f).map_err(crate::fsutil::exr_io_error)
    })
}

/// The file of one AOV beside the radiance EXR: `NAME.exr` → `NAME.<aov>.exr`.
pub fn aov_path(exr_path: &Path, aov: super::Aov) -> PathBuf {
    exr_path.with_extension(format!("{}.exr", aov.name()))
}

/// Streams one AOV image as a ZIP-compressed f32 EXR with the channels of [`super::Aov::channels`]
/// (NaN where no sample hit an object).
pub fn write_aov_exr(image: &super::AovImage, path: &Path) -> Result<(), RenderError> {
    use exr::prelude::{Encoding, Layer, LayerAttributes, SpecificChannels, WritableImage};
    let (w, h) = (image.width, image.height);
    let at = |x: usize, y: usize| image.pixels[y * w + x];
    let name = LayerAttributes::named(image.aov.name());
    write_atomic_with(path, |f| {
        let result = match image.aov.channels() {
            [c] => {
                let ch = SpecificChannels::build()
                    .with_channel(*c)
                    .with_pixel_fn(|p: exr::prelude::Vec2<usize>| (at(p.x(), p.y())[0],));
                exr::image::Image::from_layer(Layer::new(
                    (w, h),
                    name,
                    Encoding::SMALL_LOSSLESS,
                    ch,
                ))
                .write()
                .non_parallel()
                .to_buffered(f)
            }
            [x, y, z] => {
                let ch = SpecificChannels::build()
                    .with_channel(*x)
                    .with_channel(*y)
                    .with_channel(*z)
                    .with_pixel_fn(|p: exr::prelude::Vec2<usize>| {
                        let v = at(p.x(), p.y());
                        (v[0], v[1], v[2])
                    });
                exr::image::Image::from_layer(Layer::new(
                    (w, h),
                    name,
                    Encoding::SMALL_LOSSLESS,
                    ch,
                ))
                .write()
                .non_parallel()
                .to_buffered(f)
            }
            _ => unreachable!("AOVs have one or three channels"),
        };
        result.map_err(crate::fsutil::exr_io_error)
    })
}

/// Reads channel `channel` of the first layer of an EXR as f32, row-major: `(width, height,
/// values)`. For AOV files (`Z` of a depth file, `ID` of an object-id file).
pub fn read_exr_channel(
    path: &Path,
    channel: &str,
) -> Result<(usize, usize, Vec<f32>), RenderError> {
    let bad = |reason: String| RenderError::Decode {
        path: path.to_path_buf(),
        reason,
    };
    use exr::prelude::{ReadChannels, ReadLayers};
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|e| bad(e.to_string()))?;
    let layer = image.layer_data;
    let (w, h) = (layer.size.width(), layer.size.height());
    let names: Vec<String> = layer
        .channel_data
        .list
        .iter()
        .map(|c| c.name.to_string())
        .collect();
    let ch = layer
        .channel_data
        .list
        .into_iter()
        .find(|c| c.name.to_string() == channel)
        .ok_or_else(|| {
            bad(format!(
                "no channel {channel:?} (channels: {})",
                names.join(", ")
            ))
        })?;
    let values: Vec<f32> = ch.sample_data.values_as_f32().collect();
    if values.len() != w * h {
        return Err(bad(format!(
            "channel {channel:?} has {} values for {w}×{h} px",
            values.len()
        )));
    }
    Ok((w, h, values))
}

/// The metadata sidecar of an EXR: `NAME.exr.json`.
pub fn sidecar_path(exr_path: &Path) -> PathBuf {
    crate::fsutil::with_suffix(exr_path, ".json")
}
