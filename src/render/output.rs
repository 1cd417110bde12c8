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

/// Encodes an 8-bit sRGB PNG preview, scaled so the 99.5th percentile maps to white (see
/// [`encode_png_preview_rows`]).
pub fn encode_png_preview(image: &Image) -> Result<Vec<u8>, RenderError> {
    let w = image.width;
    encode_png_preview_rows(w, image.height, &|y, row| {
        row.copy_from_slice(&image.pixels[y * w..(y + 1) * w]);
    })
}

/// The key of a finite f32 whose unsigned order is [`f32::total_cmp`]'s order.
fn order_key(v: f32) -> u32 {
    let b = v.to_bits();
    if b >> 31 == 1 {
        !b
    } else {
        b | 0x8000_0000
    }
}

/// The inverse of [`order_key`].
fn from_order_key(k: u32) -> f32 {
    f32::from_bits(if k >> 31 == 1 { k & 0x7fff_ffff } else { !k })
}

/// Rows per work item of the preview's parallel passes.
const PREVIEW_BAND: usize = 16;

/// The PNG preview of an image given row by row: `fill(y, row)` writes row `y`'s linear RGB
/// (`width` px; any order of calls, from several threads). Each pixel's channels are divided by
/// `white`, the 99.5th percentile of the finite channel means `(R + G + B) / 3`, clamped to
/// [0, 1] and encoded as 8-bit sRGB; the PNG is RGB8, fdeflate (`Fast`), Paeth filter on every
/// row.
///
/// The percentile is exact (the value a full sort would put at rank ⌊0.995 n⌋) but found without
/// keeping the means: a histogram of the top 16 bits of their order keys picks the bucket that
/// holds the rank, a second pass keeps only that bucket's values and selects among them. The
/// sRGB code of x is a step function of x's bits: a table on the top bits gives the code at the
/// start of each bucket, exact thresholds (found by bisection on the sRGB formula and the
/// division by white themselves) the rest.
/// The rows are read three times (histogram, bucket, codes), so a source that decodes on the fly
/// costs three passes over memory, not one image copy. These choices took a 16 M-px preview from
/// ≈ 1.45 s to the figures in BENCHMARKS.md; the pixels are unchanged.
pub fn encode_png_preview_rows(
    width: usize,
    height: usize,
    fill: &(dyn Fn(usize, &mut [[f32; 3]]) + Sync),
) -> Result<Vec<u8>, RenderError> {
    use rayon::prelude::*;
    const BUCKETS: usize = 1 << 16;
    let mean = |p: &[f32; 3]| (p[0] + p[1] + p[2]) / 3.0;
    let bands: Vec<(usize, usize)> = (0..height)
        .step_by(PREVIEW_BAND)
        .map(|y0| (y0, (y0 + PREVIEW_BAND).min(height)))
        .collect();
    // 1. Histogram of the finite means' order keys (top 16 bits).
    let hist = bands
        .par_iter()
        .fold(
            || (vec![0u64; BUCKETS], vec![[0.0_f32; 3]; width]),
            |(mut h, mut row), &(y0, y1)| {
                for y in y0..y1 {
                    fill(y, &mut row[..]);
                    for p in &row {
                        let m = mean(p);
                        if m.is_finite() {
                            h[(order_key(m) >> 16) as usize] += 1;
                        }
                    }
                }
                (h, row)
            },
        )
        .map(|(h, _)| h)
        .reduce(
            || vec![0u64; BUCKETS],
            |mut a, b| {
                a.iter_mut().zip(&b).for_each(|(a, b)| *a += b);
                a
            },
        );
    let n: u64 = hist.iter().sum();
    let at = (n as f64 * 0.995) as u64;
    let white = if at < n {
        // 2. The bucket holding rank `at`, its values, and the one at the rank among them.
        let (mut bucket, mut before) = (0usize, 0u64);
        while before + hist[bucket] <= at {
            before += hist[bucket];
            bucket += 1;
        }
        let mut keys: Vec<u32> = bands
            .par_iter()
            .fold(
                || (Vec::new(), vec![[0.0_f32; 3]; width]),
                |(mut keys, mut row), &(y0, y1)| {
                    for y in y0..y1 {
                        fill(y, &mut row[..]);
                        for p in &row {
                            let m = mean(p);
                            if m.is_finite() && (order_key(m) >> 16) as usize == bucket {
                                keys.push(order_key(m));
                            }
                        }
                    }
                    (keys, row)
                },
            )
            .map(|(k, _)| k)
            .reduce(Vec::new, |mut a, mut b| {
                a.append(&mut b);
                a
            });
        let rank = (at - before) as usize;
        from_order_key(*keys.select_nth_unstable(rank).1)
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
    // `first[k]`: the smallest x > 0 (as f32 bits, which order positive floats) that maps to k or
    // more, by bisection on `srgb`.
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
    // The same thresholds on v itself: `v_first[k]` is the smallest v > 0 (as bits) whose
    // x = clamp(v / white, 0, 1), divided as below, is at least `first[k]` (the division is
    // monotone in v, so bisection finds it). The code of v > 0 is then the number of `v_first`
    // entries ≤ its bits, without a division per value; v ≤ 0 and NaN give x = 0, −0 or NaN,
    // code 0, as `srgb` does.
    let x_of = |v: f32| (v / white).clamp(0.0, 1.0);
    let mut v_first = [0u32; 256];
    for (k, f) in v_first.iter_mut().enumerate().skip(1) {
        let reaches = |b: u32| {
            let x = x_of(f32::from_bits(b));
            x > 0.0 && x.to_bits() >= first[k]
        };
        let (mut lo, mut hi) = (1u32, f32::INFINITY.to_bits());
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if reaches(mid) {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        *f = lo;
    }
    // A table over the bits between the first and the last threshold, in buckets of 2^SHIFT
    // (0.2 % of the value; neighbouring thresholds are ≥ 0.9 % apart): `start` is the code at a
    // bucket's start, `next` the threshold after it; the walk after the step is a safety net
    // that does not run for this curve.
    const SHIFT: u32 = 14;
    let (lo_bits, hi_bits) = (v_first[1], v_first[255]);
    let count_le = |bits: u32| v_first[1..].partition_point(|&t| t <= bits);
    let buckets = ((hi_bits - lo_bits) >> SHIFT) as usize + 1;
    let start: Vec<u8> = (0..buckets)
        .map(|i| count_le(lo_bits + ((i as u32) << SHIFT)) as u8)
        .collect();
    let next: Vec<u32> = start
        .iter()
        .map(|&k| v_first.get(usize::from(k) + 1).copied().unwrap_or(u32::MAX))
        .collect();
    let to_srgb = |v: f32| -> u8 {
        if v.is_nan() || v <= 0.0 {
            return srgb(x_of(v)); // 0, −0, negative and NaN: 0
        }
        let bits = v.to_bits();
        if bits < lo_bits {
            return 0;
        }
        if bits >= hi_bits {
            return 255;
        }
        let i = ((bits - lo_bits) >> SHIFT) as usize;
        let mut k = usize::from(start[i]) + usize::from(bits >= next[i]);
        while k < 255 && v_first[k + 1] <= bits {
            k += 1;
        }
        k as u8
    };
    // 3. The 8-bit image.
    let mut buf = vec![0u8; width * height * 3];
    if width > 0 {
        buf.par_chunks_mut(width * 3 * PREVIEW_BAND)
            .enumerate()
            .for_each_init(
                || vec![[0.0_f32; 3]; width],
                |row, (band, out)| {
                    for (i, line) in out.chunks_mut(width * 3).enumerate() {
                        fill(band * PREVIEW_BAND + i, &mut row[..]);
                        for (d, p) in line.chunks_exact_mut(3).zip(row.iter()) {
                            d[0] = to_srgb(p[0]);
                            d[1] = to_srgb(p[1]);
                            d[2] = to_srgb(p[2]);
                        }
                    }
                },
            );
    }
    // fdeflate (`Fast`) with the Paeth filter on every row: the adaptive choice (all five filters
    // tried per row) cost more than the compression and saved little on these images.
    let mut out = Vec::new();
    use image::ImageEncoder;
    image::codecs::png::PngEncoder::new_with_quality(
        &mut out,
        image::codecs::png::CompressionType::Fast,
        image::codecs::png::FilterType::Paeth,
    )
    .write_image(
        &buf,
        width as u32,
        height as u32,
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
