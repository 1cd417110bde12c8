//! Virtual depth of an FPC raw image by sub-pixel matching between neighbouring micro-images.
//!
//! The raw image is divided by the white image (vignetting). For each pair of lattice neighbours
//! A, B with MICs `m_A`, `m_B` (`e = m_B − m_A`, length L), a scene point's two images lie
//! `e · (1 + δ / L)` apart, δ the disparity relative to the MIC spacing. A square patch of A
//! centred at `m_A − (δ/2) ê` is compared with one of B at `m_B + (δ/2) ê` (zero-mean normalised
//! cross-correlation, bilinear samples), so both stay near their micro-image centres: first over
//! the whole range of δ that virtual depths [`DepthOptions::v_range`] give, with a small patch,
//! then around the best δ with the largest patch that fits (0.8 of the micro-image radius), in
//! 0.1 px steps refined by a parabola through the best three. The ratio t = 1 + δ / L gives the
//! virtual depth v = s / (k · t − 1) ([`crate::camera::fpc`]). A micro-image's depth is the median
//! of its pairs; `virtual_depth_median` the median over micro-images.
use serde::Serialize;

use super::calibrate::{MicroImage, MicroImages};
use crate::camera::fpc::FpcGeometry;
use crate::camera::Camera;
use crate::lightfield::{LightFieldError, PlanarImage};

/// Settings of the depth estimation.
#[derive(Debug, Clone, Copy)]
pub struct DepthOptions {
    /// Virtual depths searched (|v|, ascending).
    pub v_range: [f64; 2],
    /// Smallest accepted normalised cross-correlation of a match.
    pub min_correlation: f64,
    /// Smallest relative contrast (standard deviation / mean) of a patch worth matching.
    pub min_contrast: f64,
}

impl Default for DepthOptions {
    fn default() -> Self {
        Self {
            v_range: [1.5, 40.0],
            min_correlation: 0.8,
            min_contrast: 0.03,
        }
    }
}

/// The result of [`estimate_depth`].
#[derive(Debug, Clone, Serialize)]
pub struct DepthEstimate {
    /// Median over micro-images of their virtual depth.
    pub virtual_depth_median: Option<f64>,
    /// Mean over micro-images.
    pub virtual_depth_mean: Option<f64>,
    /// Median per lens type (`None` where no micro-image of the type has a depth).
    pub virtual_depth_median_by_type: Vec<Option<f64>>,
    /// Micro-images on the sensor.
    pub micro_images: usize,
    /// Micro-images with a depth.
    pub micro_images_with_depth: usize,
    /// Neighbour pairs tried.
    pub pairs: usize,
    /// Pairs matched (textured and correlated).
    pub pairs_matched: usize,
    /// Measured MIC pitch, px.
    pub pitch_px: f64,
    /// Lens types estimated from the white image (else the camera file's pattern).
    pub lens_types_from_white: bool,
    /// Fraction of micro-images whose estimated type is the camera file's.
    pub lens_type_agreement: f64,
    /// Per micro-image (in [`MicroImages::images`] order) its virtual depth.
    #[serde(skip)]
    pub per_micro_image: Vec<Option<f64>>,
    /// The micro-images with a depth: lattice index, type, MIC (px) and virtual depth.
    pub depths: Vec<MicroImageDepth>,
}

/// One micro-image's virtual depth (the JSON list of `fpc depth`).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct MicroImageDepth {
    /// Lattice column.
    pub i: u32,
    /// Lattice row.
    pub j: u32,
    /// Lens type.
    pub lens_type: u8,
    /// MIC, px (x right, y down).
    pub centre_px: [f64; 2],
    /// Median virtual depth of its matched pairs.
    pub virtual_depth: f64,
    /// Pairs it was matched in.
    pub pairs: usize,
}

/// The white-normalised luminance: NaN where the white image is below 5 % of its maximum.
pub fn normalise(raw: &PlanarImage, white: &PlanarImage) -> Result<PlanarImage, LightFieldError> {
    if raw.width != white.width || raw.height != white.height {
        return Err(LightFieldError::shape(
            "raw image",
            format!(
                "{} × {} px, the white image is {} × {}",
                raw.width, raw.height, white.width, white.height
            ),
        ));
    }
    let (r, w) = (raw.luminance(), white.luminance());
    let w_max = w.data.iter().copied().fold(0.0f32, f32::max);
    if w_max.is_nan() || w_max <= 0.0 {
        return Err(LightFieldError::shape("white image", "is black"));
    }
    let data = r
        .data
        .iter()
        .zip(&w.data)
        .map(|(&a, &b)| if b > 0.05 * w_max { a / b } else { f32::NAN })
        .collect();
    PlanarImage::new(r.width, r.height, 1, data)
}

/// Bilinear sample at pixel coordinates (x, y); `None` outside or next to a NaN.
#[inline]
pub fn bilinear(img: &PlanarImage, x: f64, y: f64) -> Option<f64> {
    if !(x >= 0.0 && y >= 0.0) {
        return None;
    }
    let (x0, y0) = (x.floor() as usize, y.floor() as usize);
    if x0 + 1 >= img.width || y0 + 1 >= img.height {
        return None;
    }
    let (fx, fy) = (x - x0 as f64, y - y0 as f64);
    let at = |xx: usize, yy: usize| f64::from(img.data[yy * img.width + xx]);
    let v = (1.0 - fy) * ((1.0 - fx) * at(x0, y0) + fx * at(x0 + 1, y0))
        + fy * ((1.0 - fx) * at(x0, y0 + 1) + fx * at(x0 + 1, y0 + 1));
    v.is_finite().then_some(v)
}

/// Samples a (2h + 1)² patch centred at `c`; `None` if any sample is missing.
fn patch(img: &PlanarImage, c: [f64; 2], h: i32, out: &mut Vec<f64>) -> bool {
    out.clear();
    for dy in -h..=h {
        for dx in -h..=h {
            match bilinear(img, c[0] + f64::from(dx), c[1] + f64::from(dy)) {
                Some(v) => out.push(v),
                None => return false,
            }
        }
    }
    true
}

/// Zero-mean normalised cross-correlation of two equal-length sample sets.
fn zncc(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        let (p, q) = (x - ma, y - mb);
        sab += p * q;
        saa += p * p;
        sbb += q * q;
    }
    if saa <= 0.0 || sbb <= 0.0 {
        return -1.0;
    }
    sab / (saa * sbb).sqrt()
}

/// Relative contrast (standard deviation / mean) of a sample set.
fn contrast(a: &[f64]) -> f64 {
    let n = a.len() as f64;
    let m = a.iter().sum::<f64>() / n;
    let var = a.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n;
    if m.abs() > 0.0 {
        var.sqrt() / m.abs()
    } else {
        0.0
    }
}

/// Correlation of the pair at disparity δ with half-size h (`None`: a patch leaves valid data).
fn score(
    img: &PlanarImage,
    a: &MicroImage,
    b: &MicroImage,
    u: [f64; 2],
    delta: f64,
    h: i32,
    buf: &mut (Vec<f64>, Vec<f64>),
) -> Option<f64> {
    let ca = [
        a.centre_px[0] - 0.5 * delta * u[0],
        a.centre_px[1] - 0.5 * delta * u[1],
    ];
    let cb = [
        b.centre_px[0] + 0.5 * delta * u[0],
        b.centre_px[1] + 0.5 * delta * u[1],
    ];
    if !patch(img, ca, h, &mut buf.0) || !patch(img, cb, h, &mut buf.1) {
        return None;
    }
    Some(zncc(&buf.0, &buf.1))
}

/// Matches one neighbour pair: the disparity δ (px) or `None`.
fn match_pair(
    img: &PlanarImage,
    mi: &MicroImages,
    a: &MicroImage,
    b: &MicroImage,
    delta_range: [f64; 2],
    opts: &DepthOptions,
) -> Option<f64> {
    let e = [
        b.centre_px[0] - a.centre_px[0],
        b.centre_px[1] - a.centre_px[1],
    ];
    let l = e[0].hypot(e[1]);
    let u = [e[0] / l, e[1] / l];
    let r = mi.radius_px;
    let d_abs_max = delta_range[0].abs().max(delta_range[1].abs());
    let h_coarse = ((0.8 * r - 0.5 * d_abs_max).floor() as i32).max(2);
    let mut buf = (Vec::new(), Vec::new());
    // Texture check on A's central patch.
    if !patch(img, a.centre_px, h_coarse, &mut buf.0) || contrast(&buf.0) < opts.min_contrast {
        return None;
    }
    let mut best: Option<(f64, f64)> = None;
    let steps = ((delta_range[1] - delta_range[0]) / 0.5).ceil().max(1.0) as usize;
    for s in 0..=steps {
        let d = delta_range[0] + (delta_range[1] - delta_range[0]) * s as f64 / steps as f64;
        if let Some(c) = score(img, a, b, u, d, h_coarse, &mut buf) {
            if best.is_none_or(|(_, bc)| c > bc) {
                best = Some((d, c));
            }
        }
    }
    let (d0, _) = best?;
    // The fine patch stays in the micro-image's core (a third of its radius each side): toward
    // the rim the white normalisation and the cell edge bias the match (measured: on a Batis
    // Keplerian design at v ≈ 7.8 a ±8 px patch read v 4.8 % low, a ±4 px one 1 % low).
    let h_fine = ((0.32 * r).round() as i32)
        .max(3)
        .min(((0.8 * r - 0.5 * (d0.abs() + 1.0)).floor() as i32).max(3));
    let fine: Vec<(f64, Option<f64>)> = (-10..=10)
        .map(|s| {
            let d = d0 + 0.1 * f64::from(s);
            (d, score(img, a, b, u, d, h_fine, &mut buf))
        })
        .collect();
    let (k, d1, c1) = fine
        .iter()
        .enumerate()
        .filter_map(|(k, &(d, c))| c.map(|c| (k, d, c)))
        .max_by(|x, y| x.2.total_cmp(&y.2))?;
    if c1 < opts.min_correlation || k == 0 || k + 1 == fine.len() {
        return None;
    }
    let (cm, cp) = (fine[k - 1].1?, fine[k + 1].1?);
    let denom = cm - 2.0 * c1 + cp;
    let off = if denom < 0.0 {
        0.5 * (cm - cp) / denom
    } else {
        0.0
    };
    let d = d1 + 0.1 * off.clamp(-1.0, 1.0);
    (d >= delta_range[0].min(delta_range[1]) && d <= delta_range[0].max(delta_range[1]))
        .then_some(d)
}

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// Estimates virtual depth from an FPC raw image and its white image (module docs).
pub fn estimate_depth(
    camera: &Camera,
    raw: &PlanarImage,
    white: &PlanarImage,
    opts: &DepthOptions,
) -> Result<(DepthEstimate, MicroImages), LightFieldError> {
    let g = FpcGeometry::of(camera).map_err(|e| LightFieldError::param("camera", e.to_string()))?;
    if !(opts.v_range[0] > 0.0 && opts.v_range[1] > opts.v_range[0]) {
        return Err(LightFieldError::param(
            "v_range",
            format!("need 0 < min < max, got {:?}", opts.v_range),
        ));
    }
    let mi = MicroImages::calibrate(camera, white)?;
    let img = normalise(raw, white)?;
    let placed = camera.mla.expect("FPC has an MLA");
    let d_ml = placed.mla.d_ml_mm;
    let mut per_pair: Vec<Vec<f64>> = vec![Vec::new(); mi.images.len()];
    // Multi-focus arrays: pairs of the same type too (the second ring, √3 pitches apart on the
    // hexagonal lattice, where both micro-images carry the same blur); a micro-image's depth is
    // the median of its same-type pairs when it has any.
    let mut per_same: Vec<Vec<f64>> = vec![Vec::new(); mi.images.len()];
    let multi = g.lens_types > 1 && placed.mla.lattice == crate::camera::Lattice::Hexagonal;
    let far_ring = 3f64.sqrt() * d_ml;
    let (mut pairs, mut matched) = (0, 0);
    // Index of each image for neighbour lookup.
    let position: std::collections::HashMap<(u32, u32), usize> = mi
        .images
        .iter()
        .enumerate()
        .map(|(n, m)| (m.ij, n))
        .collect();
    let near: &[(i64, i64)] = &[(1, 0), (-1, 1), (0, 1), (1, 1)];
    let second: &[(i64, i64)] = &[(-2, 1), (-1, 1), (1, 1), (2, 1), (-1, 2), (0, 2), (1, 2)];
    for (na, a) in mi.images.iter().enumerate() {
        let (i, j) = (i64::from(a.ij.0), i64::from(a.ij.1));
        let rings = [(near, d_ml, false), (second, far_ring, true)];
        for &(offsets, want, same) in rings.iter().take(if multi { 2 } else { 1 }) {
            for &(di, dj) in offsets {
                let Some(b) = mi.get(i + di, j + dj) else {
                    continue;
                };
                let dist = (b.lens_mm[0] - a.lens_mm[0]).hypot(b.lens_mm[1] - a.lens_mm[1]);
                if (dist - want).abs() > 1e-6 * d_ml.max(1.0) {
                    continue;
                }
                pairs += 1;
                let e = [
                    b.centre_px[0] - a.centre_px[0],
                    b.centre_px[1] - a.centre_px[1],
                ];
                let l = e[0].hypot(e[1]);
                let delta = |v: f64| l * (g.ratio_from_virtual_depth(v) - 1.0);
                // A point is in both micro-images √3 pitches apart only from |v| ≈ 2√3 on.
                let v_lo = if same {
                    opts.v_range[0].max(3.6)
                } else {
                    opts.v_range[0]
                };
                if v_lo >= opts.v_range[1] {
                    continue;
                }
                let (d_a, d_b) = (delta(v_lo), delta(opts.v_range[1]));
                let range = [d_a.min(d_b), d_a.max(d_b)];
                if let Some(d) = match_pair(&img, &mi, a, b, range, opts) {
                    let v = g.virtual_depth_from_ratio(1.0 + d / l);
                    if v.is_finite() {
                        matched += 1;
                        let target = if same { &mut per_same } else { &mut per_pair };
                        target[na].push(v);
                        target[position[&b.ij]].push(v);
                    }
                }
            }
        }
    }
    for (all, same) in per_pair.iter_mut().zip(&per_same) {
        if !same.is_empty() {
            *all = same.clone();
        }
    }
    let counts: Vec<usize> = per_pair.iter().map(Vec::len).collect();
    let per_micro_image: Vec<Option<f64>> = per_pair.iter_mut().map(|v| median(v)).collect();
    let depths = mi
        .images
        .iter()
        .zip(&per_micro_image)
        .zip(&counts)
        .filter_map(|((m, v), &n)| {
            v.map(|v| MicroImageDepth {
                i: m.ij.0,
                j: m.ij.1,
                lens_type: m.lens_type,
                centre_px: m.centre_px,
                virtual_depth: v,
                pairs: n,
            })
        })
        .collect();
    let mut all: Vec<f64> = per_micro_image.iter().flatten().copied().collect();
    let mean = (!all.is_empty()).then(|| all.iter().sum::<f64>() / all.len() as f64);
    let with_depth = all.len();
    let med = median(&mut all);
    let by_type = (0..g.lens_types)
        .map(|t| {
            let mut v: Vec<f64> = mi
                .images
                .iter()
                .zip(&per_micro_image)
                .filter(|(m, _)| m.lens_type as usize == t)
                .filter_map(|(_, v)| *v)
                .collect();
            median(&mut v)
        })
        .collect();
    Ok((
        DepthEstimate {
            virtual_depth_median: med,
            virtual_depth_mean: mean,
            virtual_depth_median_by_type: by_type,
            micro_images: mi.images.len(),
            micro_images_with_depth: with_depth,
            pairs,
            pairs_matched: matched,
            pitch_px: mi.pitch_px,
            lens_types_from_white: mi.lens_types_from_white,
            lens_type_agreement: mi.lens_type_agreement,
            per_micro_image,
            depths,
        },
        mi,
    ))
}

/// The virtual-depth map: each micro-image's disc filled with its depth (0 where none).
pub fn depth_map(
    est: &DepthEstimate,
    mi: &MicroImages,
    width: usize,
    height: usize,
) -> PlanarImage {
    let mut out = PlanarImage::zeros(width, height, 1);
    let r = mi.radius_px;
    for (m, v) in mi.images.iter().zip(&est.per_micro_image) {
        let Some(v) = v else { continue };
        let c = m.centre_px;
        let (x0, x1) = (
            (c[0] - r).floor().max(0.0) as usize,
            (c[0] + r).ceil() as usize,
        );
        let (y0, y1) = (
            (c[1] - r).floor().max(0.0) as usize,
            (c[1] + r).ceil() as usize,
        );
        for y in y0..=y1.min(height - 1) {
            for x in x0..=x1.min(width - 1) {
                if (x as f64 - c[0]).hypot(y as f64 - c[1]) <= r {
                    out.data[y * width + x] = *v as f32;
                }
            }
        }
    }
    out
}
