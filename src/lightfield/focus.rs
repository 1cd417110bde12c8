//! Focus (sharpness) measures on a region of a 2D image. Multi-channel images are scored on their
//! channel mean. Larger is sharper for every measure.
use super::image::PlanarImage;
use super::LightFieldError;

/// Focus measure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FocusMeasure {
    /// Variance of the 4-neighbour Laplacian `[0 1 0; 1 −4 1; 0 1 0]` (Pech-Pacheco et al.; the
    /// paper's choice). The default.
    #[default]
    Laplacian,
    /// Tenengrad: mean of the squared Sobel gradient magnitude `Gx² + Gy²`.
    Tenengrad,
    /// Normalised variance: `var(I) / mean(I)` (Groen et al.). Requires a positive mean.
    NormalizedVariance,
}

impl FocusMeasure {
    /// All measures, for studies.
    pub const ALL: [FocusMeasure; 3] = [
        FocusMeasure::Laplacian,
        FocusMeasure::Tenengrad,
        FocusMeasure::NormalizedVariance,
    ];
    /// Short name (`laplacian`, `tenengrad`, `normalized-variance`).
    pub fn name(self) -> &'static str {
        match self {
            FocusMeasure::Laplacian => "laplacian",
            FocusMeasure::Tenengrad => "tenengrad",
            FocusMeasure::NormalizedVariance => "normalized-variance",
        }
    }
}

impl std::str::FromStr for FocusMeasure {
    type Err = LightFieldError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "laplacian" | "variance-of-laplacian" | "lap" => Ok(FocusMeasure::Laplacian),
            "tenengrad" => Ok(FocusMeasure::Tenengrad),
            "normalized-variance" | "normalised-variance" | "nvar" => {
                Ok(FocusMeasure::NormalizedVariance)
            }
            _ => Err(LightFieldError::param(
                "measure",
                format!("`{s}` is not one of laplacian, tenengrad, normalized-variance"),
            )),
        }
    }
}

impl std::fmt::Display for FocusMeasure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Scores `img` with `measure` over the stencil centres at least `border_px` (at least 1) from
/// every edge. Sums are accumulated in `f64`.
pub fn focus_score(
    img: &PlanarImage,
    measure: FocusMeasure,
    border_px: usize,
) -> Result<f64, LightFieldError> {
    let b = border_px.max(1);
    if img.width < 2 * b + 1 || img.height < 2 * b + 1 {
        return Err(LightFieldError::shape(
            "focus region",
            format!(
                "border {b} px leaves no pixels in a {}×{} image",
                img.width, img.height
            ),
        ));
    }
    let lum;
    let plane: &[f32] = if img.channels == 1 {
        img.plane(0)
    } else {
        lum = img.luminance();
        lum.plane(0)
    };
    let w = img.width;
    let at = |x: usize, y: usize| plane[y * w + x] as f64;
    let (x0, x1, y0, y1) = (b, img.width - b, b, img.height - b);
    let n = ((x1 - x0) * (y1 - y0)) as f64;
    let score = match measure {
        FocusMeasure::Laplacian => {
            let (mut s, mut s2) = (0.0f64, 0.0f64);
            for y in y0..y1 {
                for x in x0..x1 {
                    let v =
                        at(x - 1, y) + at(x + 1, y) + at(x, y - 1) + at(x, y + 1) - 4.0 * at(x, y);
                    s += v;
                    s2 += v * v;
                }
            }
            let m = s / n;
            s2 / n - m * m
        }
        FocusMeasure::Tenengrad => {
            let mut s = 0.0f64;
            for y in y0..y1 {
                for x in x0..x1 {
                    let gx = (at(x + 1, y - 1) + 2.0 * at(x + 1, y) + at(x + 1, y + 1))
                        - (at(x - 1, y - 1) + 2.0 * at(x - 1, y) + at(x - 1, y + 1));
                    let gy = (at(x - 1, y + 1) + 2.0 * at(x, y + 1) + at(x + 1, y + 1))
                        - (at(x - 1, y - 1) + 2.0 * at(x, y - 1) + at(x + 1, y - 1));
                    s += gx * gx + gy * gy;
                }
            }
            s / n
        }
        FocusMeasure::NormalizedVariance => {
            let (mut s, mut s2) = (0.0f64, 0.0f64);
            for y in y0..y1 {
                for x in x0..x1 {
                    let v = at(x, y);
                    s += v;
                    s2 += v * v;
                }
            }
            let m = s / n;
            if m <= 0.0 {
                return Err(LightFieldError::param(
                    "measure",
                    format!("normalized variance needs a positive mean intensity, got {m}"),
                ));
            }
            (s2 / n - m * m) / m
        }
    };
    Ok(score)
}

/// Half-width (px) of the Gaussian kernel [`gaussian_blur`] uses for `sigma_px`: `ceil(3σ)`.
/// A focus region cropped by [`crate::lightfield::refocus::valid_border_px`] must grow by this
/// much so the kernel never reaches the wrapped or uncovered edge pixels.
pub fn prefilter_reach_px(sigma_px: f64) -> usize {
    (3.0 * sigma_px).ceil().max(0.0) as usize
}

/// Separable Gaussian low-pass of standard deviation `sigma_px` (kernel half-width
/// [`prefilter_reach_px`], normalised, taps clamped at the edges; every channel).
///
/// Used as a focus-measure pre-filter: each view pixel of an SPC is one microlens, so a scene
/// with sharp edges (the Siemens star) is aliased in the views, and shifting an aliased view by a
/// fraction of a pixel (phase shift = band-limited interpolation) adds interpolation ringing
/// near the Nyquist frequency whose Laplacian energy grows with the fractional part of the
/// outer views' shifts. That biases the focus optimum away from shifts where the views move by
/// whole pixels (see `tests/lightfield_shift_bias.rs`). Weighting the spectrum by
/// `exp(−2π²σ²f²)` before the measure removes the aliased band (σ = 1 px: 0.7 % left at Nyquist).
pub fn gaussian_blur(img: &PlanarImage, sigma_px: f64) -> Result<PlanarImage, LightFieldError> {
    if !(sigma_px > 0.0 && sigma_px.is_finite()) {
        return Err(LightFieldError::param(
            "prefilter_sigma_px",
            format!("{sigma_px} must be > 0 and finite"),
        ));
    }
    let r = prefilter_reach_px(sigma_px) as isize;
    let taps: Vec<f64> = (-r..=r)
        .map(|d| (-0.5 * (d as f64 / sigma_px).powi(2)).exp())
        .collect();
    let norm: f64 = taps.iter().sum();
    let taps: Vec<f64> = taps.iter().map(|t| t / norm).collect();
    let (w, h) = (img.width, img.height);
    let clamp = |v: isize, n: usize| v.clamp(0, n as isize - 1) as usize;
    let mut out = Vec::with_capacity(img.data.len());
    for c in 0..img.channels {
        let plane = img.plane(c);
        let mut tmp = vec![0.0f64; w * h];
        for y in 0..h {
            let row = &plane[y * w..(y + 1) * w];
            for x in 0..w {
                tmp[y * w + x] = taps
                    .iter()
                    .enumerate()
                    .map(|(q, t)| t * row[clamp(x as isize + q as isize - r, w)] as f64)
                    .sum();
            }
        }
        for y in 0..h {
            for x in 0..w {
                let v: f64 = taps
                    .iter()
                    .enumerate()
                    .map(|(q, t)| t * tmp[clamp(y as isize + q as isize - r, h) * w + x])
                    .sum();
                out.push(v as f32);
            }
        }
    }
    Ok(PlanarImage {
        width: w,
        height: h,
        channels: img.channels,
        data: out,
    })
}
