//! Shift search (the paper's Experiment II line search) and the inverse stack search.
//!
//! The search refocuses the channel-mean light field (refocusing is linear, so this equals scoring
//! the luminance of the refocused image) and scores a fixed region: the pixels that every view
//! covers for every shift in the range ([`valid_border_px`] of the largest `|S|`, plus one pixel
//! for the stencil), so the region does not change with `S` and edges cannot bias the optimum.
//! Coarse grid first, then golden-section refinement inside the bracket around the best grid point.
use super::field::LightField;
use super::focus::{focus_score, gaussian_blur, prefilter_reach_px, FocusMeasure};
use super::image::PlanarImage;
use super::refocus::{valid_border_px, RefocusMethod, Refocuser};
use super::LightFieldError;

/// A closed shift range `[min_px, max_px]` with `min_px < max_px`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ShiftRange {
    /// Lower end (px).
    pub min_px: f64,
    /// Upper end (px).
    pub max_px: f64,
}

impl ShiftRange {
    /// A range; fails unless both ends are finite and `min_px < max_px`.
    pub fn new(min_px: f64, max_px: f64) -> Result<Self, LightFieldError> {
        if !min_px.is_finite() || !max_px.is_finite() {
            return Err(LightFieldError::param(
                "range",
                format!("{min_px}:{max_px} has a non-finite end"),
            ));
        }
        if min_px >= max_px {
            return Err(LightFieldError::param(
                "range",
                format!("{min_px}:{max_px} is empty (need min < max)"),
            ));
        }
        Ok(Self { min_px, max_px })
    }
}

impl std::str::FromStr for ShiftRange {
    type Err = LightFieldError;
    /// Parses `A:B`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (a, b) = s.split_once(':').ok_or_else(|| {
            LightFieldError::param("range", format!("`{s}` is not of the form A:B"))
        })?;
        let p = |t: &str| {
            t.trim()
                .parse::<f64>()
                .map_err(|e| LightFieldError::param("range", format!("`{t}` in `{s}`: {e}")))
        };
        Self::new(p(a)?, p(b)?)
    }
}

/// Options of [`search_shift`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SearchOptions {
    /// Shift range searched.
    pub range: ShiftRange,
    /// Coarse grid step (px); the grid includes both ends of the range.
    pub coarse_step_px: f64,
    /// Golden-section stopping bracket width (px).
    pub tolerance_px: f64,
    /// Refocusing method.
    pub method: RefocusMethod,
    /// Focus measure.
    pub measure: FocusMeasure,
    /// Gaussian pre-filter of the refocused image before the focus measure (σ in px,
    /// [`gaussian_blur`]); `None` (the paper's method): the measure sees the refocused image as
    /// it is. On aliased views (sharp-edged scenes) the unfiltered measure is biased by up to
    /// ±0.035 px toward fractional view shifts; σ = 2 px leaves 0.0017 px mean on the synthetic
    /// star (see [`gaussian_blur`]).
    #[serde(default)]
    pub prefilter_sigma_px: Option<f64>,
}

impl SearchOptions {
    /// Defaults: coarse step 0.05 px, tolerance 1e-4 px, phase-shift refocus, variance of the
    /// Laplacian, no pre-filter.
    pub fn new(range: ShiftRange) -> Self {
        Self {
            range,
            coarse_step_px: 0.05,
            tolerance_px: 1e-4,
            method: RefocusMethod::default(),
            measure: FocusMeasure::default(),
            prefilter_sigma_px: None,
        }
    }
}

/// Focus score of `img` with the optional pre-filter; `border_px` is the unfiltered border (the
/// pre-filter's reach is added to it).
fn score_prefiltered(
    img: PlanarImage,
    measure: FocusMeasure,
    border_px: usize,
    prefilter_sigma_px: Option<f64>,
) -> Result<f64, LightFieldError> {
    match prefilter_sigma_px {
        None => focus_score(&img, measure, border_px),
        Some(sigma) => focus_score(
            &gaussian_blur(&img, sigma)?,
            measure,
            border_px + prefilter_reach_px(sigma),
        ),
    }
}

/// Result of [`search_shift`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ShiftEstimate {
    /// Sharpest shift (px).
    pub shift_px: f64,
    /// Refinement uncertainty (px): `sqrt(tol² + (S_golden − S_parabola)²)`, where `S_parabola` is the
    /// vertex of the parabola through the three coarse points around the best one. It measures how
    /// well the optimum is pinned down by the samples, not a bias of the focus measure itself.
    pub uncertainty_px: f64,
    /// Focus score at `shift_px`.
    pub score: f64,
    /// Number of refocus + score evaluations.
    pub evaluations: usize,
    /// True if the best coarse point is an end of the range (the optimum may lie outside).
    pub at_range_edge: bool,
    /// Refocusing method used.
    pub method: RefocusMethod,
    /// Focus measure used.
    pub measure: FocusMeasure,
    /// Coarse curve `(shift_px, score)`.
    pub coarse: Vec<(f64, f64)>,
}

/// Searches the sharpest shift of `lf` in `opts.range`.
pub fn search_shift(
    lf: &LightField,
    opts: &SearchOptions,
) -> Result<ShiftEstimate, LightFieldError> {
    let range = ShiftRange::new(opts.range.min_px, opts.range.max_px)?;
    if !(opts.coarse_step_px > 0.0 && opts.coarse_step_px.is_finite()) {
        return Err(LightFieldError::param(
            "coarse_step_px",
            format!("{} must be > 0", opts.coarse_step_px),
        ));
    }
    if !(opts.tolerance_px > 0.0 && opts.tolerance_px.is_finite()) {
        return Err(LightFieldError::param(
            "tolerance_px",
            format!("{} must be > 0", opts.tolerance_px),
        ));
    }
    let lum = lf.luminance();
    let refocuser = Refocuser::new(&lum, opts.method);
    let border = valid_border_px(lf, range.min_px.abs().max(range.max_px.abs())) + 1;
    let mut evaluations = 0usize;
    let mut eval = |s: f64| -> Result<f64, LightFieldError> {
        evaluations += 1;
        score_prefiltered(
            refocuser.refocus(s)?,
            opts.measure,
            border,
            opts.prefilter_sigma_px,
        )
    };
    let span = range.max_px - range.min_px;
    let n = ((span / opts.coarse_step_px).ceil() as usize).max(2) + 1;
    let step = span / (n - 1) as f64;
    let mut coarse = Vec::with_capacity(n);
    for q in 0..n {
        let s = range.min_px + step * q as f64;
        coarse.push((s, eval(s)?));
    }
    let best = (0..n)
        .max_by(|&a, &b| coarse[a].1.total_cmp(&coarse[b].1))
        .unwrap_or(0);
    let at_range_edge = best == 0 || best == n - 1;
    // Parabola vertex through the coarse neighbours (for the uncertainty).
    let parabola = if !at_range_edge {
        let (fm, f0, fp) = (coarse[best - 1].1, coarse[best].1, coarse[best + 1].1);
        let den = fm - 2.0 * f0 + fp;
        if den < 0.0 {
            coarse[best].0 + 0.5 * step * (fm - fp) / den
        } else {
            coarse[best].0
        }
    } else {
        coarse[best].0
    };
    // Golden-section maximisation in the bracket around the best coarse point.
    let (mut shift_px, mut score) = crate::numeric::golden_section_max(
        &mut eval,
        coarse[best.saturating_sub(1)].0,
        coarse[(best + 1).min(n - 1)].0,
        opts.tolerance_px,
        usize::MAX,
    )?;
    if coarse[best].1 > score {
        shift_px = coarse[best].0;
        score = coarse[best].1;
    }
    let uncertainty_px = (opts.tolerance_px.powi(2) + (shift_px - parabola).powi(2)).sqrt();
    Ok(ShiftEstimate {
        shift_px,
        uncertainty_px,
        score,
        evaluations,
        at_range_edge,
        method: opts.method,
        measure: opts.measure,
        coarse,
    })
}

/// Result of [`sharpest_of_stack`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StackPick {
    /// Index of the sharpest light field.
    pub index: usize,
    /// Sub-index position of the optimum from a parabola through the best score and its
    /// neighbours (equals `index` at the ends of the stack).
    pub refined_index: f64,
    /// Score of every light field, in stack order.
    pub scores: Vec<f64>,
}

/// The inverse search (paper's Experiment II, `o(S)`): refocuses every light field of `stack` at
/// the same `shift_px` and returns the sharpest. All light fields must have the same shape.
pub fn sharpest_of_stack(
    stack: &[LightField],
    shift_px: f64,
    method: RefocusMethod,
    measure: FocusMeasure,
) -> Result<StackPick, LightFieldError> {
    sharpest_of_stack_prefiltered(stack, shift_px, method, measure, None)
}

/// [`sharpest_of_stack`] with the focus-measure pre-filter of
/// [`SearchOptions::prefilter_sigma_px`].
pub fn sharpest_of_stack_prefiltered(
    stack: &[LightField],
    shift_px: f64,
    method: RefocusMethod,
    measure: FocusMeasure,
    prefilter_sigma_px: Option<f64>,
) -> Result<StackPick, LightFieldError> {
    let first = stack
        .first()
        .ok_or_else(|| LightFieldError::param("stack", "no light fields given"))?;
    let shape = |l: &LightField| (l.n_i(), l.n_j(), l.n_k(), l.n_l());
    let border = valid_border_px(first, shift_px.abs()) + 1;
    let mut scores = Vec::with_capacity(stack.len());
    for (idx, lf) in stack.iter().enumerate() {
        if shape(lf) != shape(first) {
            return Err(LightFieldError::shape(
                format!("stack light field {idx}"),
                format!(
                    "shape {:?} differs from light field 0 {:?}",
                    shape(lf),
                    shape(first)
                ),
            ));
        }
        let lum = lf.luminance();
        let img = Refocuser::new(&lum, method).refocus(shift_px)?;
        scores.push(score_prefiltered(img, measure, border, prefilter_sigma_px)?);
    }
    let index = (0..scores.len())
        .max_by(|&a, &b| scores[a].total_cmp(&scores[b]))
        .unwrap_or(0);
    let refined_index = if index > 0 && index + 1 < scores.len() {
        let (fm, f0, fp) = (scores[index - 1], scores[index], scores[index + 1]);
        let den = fm - 2.0 * f0 + fp;
        if den < 0.0 {
            index as f64 + 0.5 * (fm - fp) / den
        } else {
            index as f64
        }
    } else {
        index as f64
    };
    Ok(StackPick {
        index,
        refined_index,
        scores,
    })
}
