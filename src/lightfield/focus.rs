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
    pub const ALL: [FocusMeasure; 3] =
        [FocusMeasure::Laplacian, FocusMeasure::Tenengrad, FocusMeasure::NormalizedVariance];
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
            "normalized-variance" | "normalised-variance" | "nvar" => Ok(FocusMeasure::NormalizedVariance),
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
pub fn focus_score(img: &PlanarImage, measure: FocusMeasure, border_px: usize) -> Result<f64, LightFieldError> {
    let b = border_px.max(1);
    if img.width < 2 * b + 1 || img.height < 2 * b + 1 {
        return Err(LightFieldError::shape(
            "focus region",
            format!("border {b} px leaves no pixels in a {}×{} image", img.width, img.height),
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
                    let v = at(x - 1, y) + at(x + 1, y) + at(x, y - 1) + at(x, y + 1) - 4.0 * at(x, y);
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
