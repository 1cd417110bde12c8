//! Error budget: every measured difference from the paper's models split into image processing
//! (measured − exact) and optics (exact − model), with the exact-ray ground truth of
//! [`crate::camera::truth`] as the middle term.
//!
//! Per setup and distance o of the Experiment II stack:
//! - **S**: S_measured(o) − S_exact(o) and S_exact(o) − S(o) (Eq. 6). S_exact is the on-axis exact
//!   shift with the measurement's views.
//! - **o(S)**: for each preset shift S, (o_measured − o_exact(S))/o_exact and
//!   (o_exact(S) − o(S))/o(S) (Eq. 7). o_exact(S) inverts S_exact: the optics term
//!   δ(o) = S_exact − S(o) is interpolated linearly in 1/o between the stack's distances (held
//!   constant beyond its ends) and S(o) + δ(o) = S is solved by Newton steps in 1/o.
//! - **ERR_õ** (Exp. III): (õ(S) − o)/o with S measured, S exact, against Eq. 13.
//! - **ERR_S̃** (Exp. IV): (o(S̃(o)) − o)/o with o measured and o_exact(S̃(o)), against Eq. 15.
//! - **Experiment V**: |RMSE(Eq. 32) − RMSE(fitted)| on the measured and on the exact shifts.
//!
//! Means are over absolute values (as the paper's statistics) and, for the signed picture, over
//! signed values.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::error::ExperimentError;
use super::exp5::{self, Exp5Setup};
use super::measure::SetupMeasurement;
use super::paper;
use super::report::{self, fmt_sig, Curve, Panel, Table};
use super::setups::{invalid, BuiltSetup, HarnessError};
use crate::camera::truth::{camera_truth_sampled, Sampling, TruthOptions};
use crate::model::pertuz::{FitOptions, ShiftDistance};
use crate::model::{errors, refocus, SpcParams};

/// Budget settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BudgetConfig {
    /// Grid points across the pupil per exact shift ([`TruthOptions::rays_across`]).
    pub rays_across: u32,
}

impl BudgetConfig {
    /// Quick runs: 60 across (≈ 128 × 2 800 rays per distance, plus the sampling term).
    pub fn quick() -> Self {
        Self { rays_across: 60 }
    }
    /// Paper scale: 100 across (≈ 128 × 7 900 rays per distance, plus the sampling term).
    pub fn full() -> Self {
        Self { rays_across: 100 }
    }
}

/// One distance of the shift budget.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ShiftPoint {
    /// Ground-truth distance (mm from H_scene).
    pub o_mm: f64,
    /// Measured S (px).
    pub s_measured_px: f64,
    /// Exact S (px): what the light field holds (the truth's sample centroid).
    pub s_exact_px: f64,
    /// The ray bundles' displacement alone (px): S_exact without the microlens-sampling term
    /// (see [`crate::camera::truth::Estimator`]).
    #[serde(default)]
    pub s_displacement_px: f64,
    /// Eq. 6 (px).
    pub s_model_px: f64,
    /// ERR_õ with the measured S.
    pub err_o_tilde_measured: Option<f64>,
    /// ERR_õ with the exact S.
    pub err_o_tilde_exact: Option<f64>,
    /// Eq. 13.
    pub err_o_tilde_model: Option<f64>,
}

/// One preset shift of the distance budget.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DistancePoint {
    /// Preset shift (px).
    pub s_px: f64,
    /// Measured o (mm).
    pub o_measured_mm: f64,
    /// o_exact(S) (mm).
    pub o_exact_mm: f64,
    /// Eq. 7 (mm).
    pub o_model_mm: f64,
}

/// One Experiment IV point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TildePoint {
    /// Ground-truth distance (mm).
    pub o_mm: f64,
    /// Measured ERR_S̃.
    pub measured: f64,
    /// Exact ERR_S̃: (o_exact(S̃(o)) − o)/o.
    pub exact: Option<f64>,
    /// Eq. 15.
    pub model: Option<f64>,
}

/// One setup's budget.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SetupBudget {
    /// Setup name.
    pub name: String,
    /// Focused at infinity?
    pub infinite_focus: bool,
    /// Views per axis of the measurement (and the truth).
    pub views: Option<usize>,
    /// The measurement's focus-measure pre-filter σ (px; `None`: the paper's unfiltered measure,
    /// see [`crate::lightfield::SearchOptions::prefilter_sigma_px`]).
    #[serde(default)]
    pub prefilter_sigma_px: Option<f64>,
    /// Shift points.
    pub shifts: Vec<ShiftPoint>,
    /// Distance points.
    pub distances: Vec<DistancePoint>,
    /// Experiment IV points.
    pub tilde: Vec<TildePoint>,
    /// Experiment V |RMSE(Eq. 32) − RMSE(fitted)| on measured shifts (mm).
    pub exp5_gap_measured_mm: Option<f64>,
    /// The same on exact shifts (mm).
    pub exp5_gap_exact_mm: Option<f64>,
}

/// Mean of |v| and mean of v (None when empty).
fn means(v: &[f64]) -> (Option<f64>, Option<f64>) {
    if v.is_empty() {
        return (None, None);
    }
    let n = v.len() as f64;
    (
        Some(v.iter().map(|x| x.abs()).sum::<f64>() / n),
        Some(v.iter().sum::<f64>() / n),
    )
}

/// One budget line: total (measured − model), image processing and optics, as mean |·| and
/// signed mean.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Split {
    /// Points.
    pub n: usize,
    /// Mean |measured − model|.
    pub total_abs: Option<f64>,
    /// Mean |measured − exact|.
    pub image_abs: Option<f64>,
    /// Mean |exact − model|.
    pub optics_abs: Option<f64>,
    /// Signed mean of measured − exact.
    pub image_signed: Option<f64>,
    /// Signed mean of exact − model.
    pub optics_signed: Option<f64>,
}

impl Split {
    /// From (measured, exact, model) triples.
    pub fn of(triples: &[(f64, f64, f64)]) -> Self {
        let total: Vec<f64> = triples.iter().map(|t| t.0 - t.2).collect();
        let image: Vec<f64> = triples.iter().map(|t| t.0 - t.1).collect();
        let optics: Vec<f64> = triples.iter().map(|t| t.1 - t.2).collect();
        Self {
            n: triples.len(),
            total_abs: means(&total).0,
            image_abs: means(&image).0,
            optics_abs: means(&optics).0,
            image_signed: means(&image).1,
            optics_signed: means(&optics).1,
        }
    }
}

impl SetupBudget {
    /// Shift split (px).
    pub fn shift_split(&self) -> Split {
        Split::of(
            &self
                .shifts
                .iter()
                .map(|p| (p.s_measured_px, p.s_exact_px, p.s_model_px))
                .collect::<Vec<_>>(),
        )
    }
    /// The exact − model term split (px): `image_*` = microlens sampling (exact − displacement),
    /// `optics_*` = optics (displacement − model).
    pub fn optics_split(&self) -> Split {
        Split::of(
            &self
                .shifts
                .iter()
                .map(|p| (p.s_exact_px, p.s_displacement_px, p.s_model_px))
                .collect::<Vec<_>>(),
        )
    }
    /// Relative distance split (fractions): (o − o_model)/o_model terms.
    pub fn distance_split(&self) -> Split {
        Split::of(
            &self
                .distances
                .iter()
                .map(|p| {
                    (
                        p.o_measured_mm / p.o_model_mm,
                        p.o_exact_mm / p.o_model_mm,
                        1.0,
                    )
                })
                .collect::<Vec<_>>(),
        )
    }
    /// ERR_õ split.
    pub fn err_o_split(&self) -> Split {
        Split::of(
            &self
                .shifts
                .iter()
                .filter_map(|p| {
                    Some((
                        p.err_o_tilde_measured?,
                        p.err_o_tilde_exact?,
                        p.err_o_tilde_model?,
                    ))
                })
                .collect::<Vec<_>>(),
        )
    }
    /// ERR_S̃ split.
    pub fn err_s_split(&self) -> Split {
        Split::of(
            &self
                .tilde
                .iter()
                .filter_map(|p| Some((p.measured, p.exact?, p.model?)))
                .collect::<Vec<_>>(),
        )
    }
}

/// o_exact(S) from the optics term δ(o) = S_exact − S(o) sampled at `points` (see module docs).
pub fn distance_exact_interp_mm(
    params: &SpcParams,
    points: &[ShiftPoint],
    s_px: f64,
) -> Option<f64> {
    // δ against u = 1/o, ascending in u.
    let mut table: Vec<(f64, f64)> = points
        .iter()
        .map(|p| (1.0 / p.o_mm, p.s_exact_px - p.s_model_px))
        .collect();
    table.sort_by(|a, b| a.0.total_cmp(&b.0));
    let delta = |u: f64| -> f64 {
        match table.iter().position(|t| t.0 >= u) {
            None => table.last().map_or(0.0, |t| t.1),
            Some(0) => table[0].1,
            Some(q) => {
                let (a, b) = (table[q - 1], table[q]);
                a.1 + (b.1 - a.1) * (u - a.0) / (b.0 - a.0)
            }
        }
    };
    let mut o = refocus::distance_mm(params, s_px).ok()?;
    for _ in 0..30 {
        let u = 1.0 / o;
        let r = refocus::shift_px(params, o).ok()? + delta(u) - s_px;
        if r.abs() < 1e-9 {
            return Some(o);
        }
        let du = 1e-5 * u;
        let slope = (refocus::shift_px(params, 1.0 / (u + du)).ok()? + delta(u + du)
            - refocus::shift_px(params, 1.0 / (u - du)).ok()?
            - delta(u - du))
            / (2.0 * du);
        let u_new = u - r / slope;
        if !(u_new > 0.0 && 1.0 / u_new > params.f_main_mm) {
            return None;
        }
        o = 1.0 / u_new;
    }
    Some(o)
}

/// Computes one setup's budget from its measurement (the exact shifts are traced here).
pub fn setup_budget(
    setup: &BuiltSetup,
    m: &SetupMeasurement,
    cfg: &BudgetConfig,
) -> Result<SetupBudget, HarnessError> {
    let p = &m.params;
    let opts = TruthOptions {
        rays_across: cfg.rays_across,
        views: m.config.views,
    };
    let mut shifts = Vec::new();
    for sd in &m.measured_shifts {
        let truth = camera_truth_sampled(
            &setup.camera,
            Some(sd.o_mm),
            &[],
            &opts,
            &Sampling::default(),
        )
        .map_err(|e| {
            invalid(
                format!("{}: exact shift at {} mm", m.name, sd.o_mm),
                e.to_string(),
            )
        })?;
        let (s_exact, s_disp) = (truth.s_exact_px, truth.field[0].s_displacement_px);
        let err_o = |s: f64| {
            refocus::distance_x0_mm(p, s)
                .ok()
                .map(|o_t| (o_t - sd.o_mm) / sd.o_mm)
        };
        shifts.push(ShiftPoint {
            o_mm: sd.o_mm,
            s_measured_px: sd.s_px,
            s_exact_px: s_exact,
            s_displacement_px: s_disp,
            s_model_px: refocus::shift_px(p, sd.o_mm)?,
            err_o_tilde_measured: err_o(sd.s_px),
            err_o_tilde_exact: err_o(s_exact),
            err_o_tilde_model: errors::err_o_tilde(p, sd.o_mm).ok(),
        });
    }
    let distances = m
        .measured_distances
        .iter()
        .filter_map(|sd| {
            Some(DistancePoint {
                s_px: sd.s_px,
                o_measured_mm: sd.o_mm,
                o_exact_mm: distance_exact_interp_mm(p, &shifts, sd.s_px)?,
                o_model_mm: refocus::distance_mm(p, sd.s_px).ok()?,
            })
        })
        .collect();
    let tilde = m
        .tilde
        .iter()
        .map(|t| {
            let exact = refocus::shift_x0_px(p, t.o_true_mm)
                .ok()
                .and_then(|s| distance_exact_interp_mm(p, &shifts, s))
                .map(|o| (o - t.o_true_mm) / t.o_true_mm);
            TildePoint {
                o_mm: t.o_true_mm,
                measured: (t.o_measured_mm - t.o_true_mm) / t.o_true_mm,
                exact,
                model: errors::err_s_tilde(p, t.o_true_mm).ok(),
            }
        })
        .collect();
    let gap = |data: Vec<ShiftDistance>| -> Option<f64> {
        let row = exp5::evaluate(
            &Exp5Setup {
                name: m.name.clone(),
                camera: *p,
                data,
            },
            &FitOptions::default(),
        )
        .ok()?;
        Some((row.ours_rmse_mm? - row.fitted.rmse_mm).abs())
    };
    let exact_data: Vec<ShiftDistance> = shifts
        .iter()
        .map(|q| ShiftDistance {
            s_px: q.s_exact_px,
            o_mm: q.o_mm,
        })
        .collect();
    Ok(SetupBudget {
        name: m.name.clone(),
        prefilter_sigma_px: m.config.prefilter_sigma_px,
        infinite_focus: p.is_focused_at_infinity(),
        views: m.config.views,
        exp5_gap_measured_mm: gap(m.measured_shifts.clone()),
        exp5_gap_exact_mm: gap(exact_data),
        shifts,
        distances,
        tilde,
    })
}

/// Pooled budget over all setups.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BudgetSummary {
    /// S (px), all setups.
    pub shift: Split,
    /// S_exact − S(o) split into microlens sampling (`image_*`) and optics (`optics_*`), px.
    pub shift_optics: Split,
    /// o(S) relative, finite focus.
    pub distance_finite: Split,
    /// o(S) relative, infinite focus.
    pub distance_infinite: Split,
    /// ERR_õ.
    pub err_o_tilde: Split,
    /// ERR_S̃.
    pub err_s_tilde: Split,
    /// Largest Experiment V gap on measured shifts (mm).
    pub exp5_gap_measured_mm: Option<f64>,
    /// Largest Experiment V gap on exact shifts (mm).
    pub exp5_gap_exact_mm: Option<f64>,
}

fn pool(rows: &[SetupBudget], f: impl Fn(&SetupBudget) -> Vec<(f64, f64, f64)>) -> Split {
    Split::of(&rows.iter().flat_map(f).collect::<Vec<_>>())
}

/// Pools `rows`.
pub fn summarise(rows: &[SetupBudget]) -> BudgetSummary {
    let shift = |b: &SetupBudget| {
        b.shifts
            .iter()
            .map(|p| (p.s_measured_px, p.s_exact_px, p.s_model_px))
            .collect()
    };
    let dist = |inf: bool| {
        move |b: &SetupBudget| -> Vec<(f64, f64, f64)> {
            if b.infinite_focus != inf {
                return Vec::new();
            }
            b.distances
                .iter()
                .map(|p| {
                    (
                        p.o_measured_mm / p.o_model_mm,
                        p.o_exact_mm / p.o_model_mm,
                        1.0,
                    )
                })
                .collect()
        }
    };
    let err_o = |b: &SetupBudget| {
        b.shifts
            .iter()
            .filter_map(|p| {
                Some((
                    p.err_o_tilde_measured?,
                    p.err_o_tilde_exact?,
                    p.err_o_tilde_model?,
                ))
            })
            .collect()
    };
    let err_s = |b: &SetupBudget| {
        b.tilde
            .iter()
            .filter_map(|p| Some((p.measured, p.exact?, p.model?)))
            .collect()
    };
    let optics = |b: &SetupBudget| {
        b.shifts
            .iter()
            .map(|p| (p.s_exact_px, p.s_displacement_px, p.s_model_px))
            .collect()
    };
    BudgetSummary {
        shift: pool(rows, shift),
        shift_optics: pool(rows, optics),
        distance_finite: pool(rows, dist(false)),
        distance_infinite: pool(rows, dist(true)),
        err_o_tilde: pool(rows, err_o),
        err_s_tilde: pool(rows, err_s),
        exp5_gap_measured_mm: rows
            .iter()
            .filter_map(|r| r.exp5_gap_measured_mm)
            .reduce(f64::max),
        exp5_gap_exact_mm: rows
            .iter()
            .filter_map(|r| r.exp5_gap_exact_mm)
            .reduce(f64::max),
    }
}

/// Files written by [`write_outputs`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BudgetFiles {
    /// Per-distance CSV.
    pub points_csv: PathBuf,
    /// Per-setup CSV.
    pub setups_csv: PathBuf,
    /// Plot.
    pub png: PathBuf,
}

fn opt(v: Option<f64>, scale: f64, sig: usize) -> String {
    v.map_or_else(|| "–".into(), |v| fmt_sig(v * scale, sig))
}

/// `a / b`, each as [`opt`] gives it to 3 significant digits.
fn pair(a: Option<f64>, b: Option<f64>, scale: f64) -> String {
    format!("{} / {}", opt(a, scale, 3), opt(b, scale, 3))
}

/// Writes `budget_points.csv`, `budget.csv` and `budget.png` into `dir`.
pub fn write_outputs(rows: &[SetupBudget], dir: &Path) -> Result<BudgetFiles, ExperimentError> {
    report::ensure_dir(dir)?;
    let mut pts = Table::new(
        "budget_points",
        &[
            "setup",
            "o_mm",
            "s_measured_px",
            "s_exact_px",
            "s_model_px",
            "image_px",
            "optics_px",
            "s_displacement_px",
            "microlens_sampling_px",
            "aberration_px",
        ],
    );
    for r in rows {
        for p in &r.shifts {
            pts.push(vec![
                r.name.clone(),
                format!("{:.3}", p.o_mm),
                format!("{:.6}", p.s_measured_px),
                format!("{:.6}", p.s_exact_px),
                format!("{:.6}", p.s_model_px),
                format!("{:+.6}", p.s_measured_px - p.s_exact_px),
                format!("{:+.6}", p.s_exact_px - p.s_model_px),
                format!("{:.6}", p.s_displacement_px),
                format!("{:+.6}", p.s_exact_px - p.s_displacement_px),
                format!("{:+.6}", p.s_displacement_px - p.s_model_px),
            ])?;
        }
    }
    let points_csv = dir.join("budget_points.csv");
    pts.write_csv(&points_csv)?;
    let setups_csv = dir.join("budget.csv");
    setup_table(rows)?.write_csv(&setups_csv)?;
    let colours = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
        (0, 0, 0),
        (100, 100, 255),
    ];
    let curve = |r: &SetupBudget, q: usize, f: &dyn Fn(&ShiftPoint) -> f64| Curve {
        label: r.name.clone(),
        rgb: colours[q % colours.len()],
        samples: r
            .shifts
            .iter()
            .map(|p| (p.s_model_px, Some(f(p))))
            .collect(),
    };
    let panels = vec![
        Panel {
            title: "image processing: S_measured − S_exact".into(),
            x_label: "S(o), Eq. 6 (px)".into(),
            y_label: "px".into(),
            curves: rows
                .iter()
                .enumerate()
                .map(|(q, r)| curve(r, q, &|p| p.s_measured_px - p.s_exact_px))
                .collect(),
            points: Vec::new(),
        },
        Panel {
            title: "optics: S_exact − S(o)".into(),
            x_label: "S(o), Eq. 6 (px)".into(),
            y_label: "px".into(),
            curves: rows
                .iter()
                .enumerate()
                .map(|(q, r)| curve(r, q, &|p| p.s_exact_px - p.s_model_px))
                .collect(),
            points: Vec::new(),
        },
    ];
    let png = dir.join("budget.png");
    report::plot_panels(&png, "Error budget of the shift S", &panels)?;
    Ok(BudgetFiles {
        points_csv,
        setups_csv,
        png,
    })
}

fn setup_table(rows: &[SetupBudget]) -> Result<Table, ExperimentError> {
    let mut t = Table::new(
        "budget",
        &[
            "setup",
            "mean |S_meas − S(o)| (px)",
            "mean |S_meas − S_exact| (px)",
            "mean |S_exact − S(o)| (px)",
            "signed image / optics (px)",
            "optics = sampling + aberration, signed (px)",
            "o(S): |meas − exact| / |exact − Eq. 7| (%)",
            "ERR_õ: |meas − exact| / |exact − Eq. 13|",
            "ERR_S̃: |meas − exact| / |exact − Eq. 15|",
            "Exp. V gap meas / exact (mm)",
        ],
    );
    for r in rows {
        let s = r.shift_split();
        let d = r.distance_split();
        let eo = r.err_o_split();
        let es = r.err_s_split();
        let so = r.optics_split();
        t.push(vec![
            r.name.clone(),
            opt(s.total_abs, 1.0, 3),
            opt(s.image_abs, 1.0, 3),
            opt(s.optics_abs, 1.0, 3),
            pair(s.image_signed, s.optics_signed, 1.0),
            pair(so.image_signed, so.optics_signed, 1.0),
            pair(d.image_abs, d.optics_abs, 100.0),
            pair(eo.image_abs, eo.optics_abs, 1.0),
            pair(es.image_abs, es.optics_abs, 1.0),
            pair(r.exp5_gap_measured_mm, r.exp5_gap_exact_mm, 1.0),
        ])?;
    }
    Ok(t)
}

/// The REPORT section: pooled split beside the paper's figures, the per-setup table and the plot.
pub fn section_md(
    rows: &[SetupBudget],
    files: &BudgetFiles,
    out: &Path,
) -> Result<String, ExperimentError> {
    let s = summarise(rows);
    let mut sigmas: Vec<Option<f64>> = rows.iter().map(|r| r.prefilter_sigma_px).collect();
    sigmas.dedup();
    let estimator = match sigmas.as_slice() {
        [None] | [] => "S_measured by the paper's method: variance of the Laplacian of the \
                        phase-shift refocused image, unfiltered (on the star's aliased views it \
                        is biased by up to ±0.035 px away from shifts where the outer views move \
                        by whole pixels; `tests/lightfield_shift_bias.rs`)."
            .to_string(),
        [Some(sg)] => format!(
            "S_measured by the variance of the Laplacian of the phase-shift refocused image \
             pre-filtered by a Gaussian of σ = {sg} px (`--focus-prefilter-px`; removes the \
             aliased band of the star's views, whose interpolation ringing biases the paper's \
             unfiltered measure by up to ±0.035 px; `--focus-prefilter-px 0` is the paper's \
             method)."
        ),
        _ => "S_measured with different focus-measure pre-filters per setup.".to_string(),
    };
    let mut t = Table::new(
        "budget_summary",
        &[
            "quantity",
            "paper (measured − model)",
            "ours: measured − model",
            "image processing: measured − exact",
            "optics: exact − model",
            "signed image / optics",
        ],
    );
    let line = |t: &mut Table, q: &str, paper: String, sp: &Split, scale: f64| {
        t.push(vec![
            q.to_string(),
            paper,
            opt(sp.total_abs, scale, 3),
            opt(sp.image_abs, scale, 3),
            opt(sp.optics_abs, scale, 3),
            pair(sp.image_signed, sp.optics_signed, scale),
        ])
    };
    line(
        &mut t,
        "II: mean |ΔS| (px)",
        format!("{}", paper::EXP2_MEAN_ABS_SHIFT_DIFF_PX),
        &s.shift,
        1.0,
    )?;
    let so = &s.shift_optics;
    t.push(vec![
        "II: S_exact − S(o), of which microlens sampling (exact − displacement)".into(),
        "–".into(),
        "–".into(),
        "–".into(),
        opt(so.image_abs, 1.0, 3),
        format!("– / {}", opt(so.image_signed, 1.0, 3)),
    ])?;
    t.push(vec![
        "II: S_exact − S(o), of which aberrations (displacement − Eq. 6)".into(),
        "–".into(),
        "–".into(),
        "–".into(),
        opt(so.optics_abs, 1.0, 3),
        format!("– / {}", opt(so.optics_signed, 1.0, 3)),
    ])?;
    line(
        &mut t,
        "II: o(S) finite, mean |Δo|/o (%)",
        format!("{}", paper::EXP2_FINITE_MEAN_REL_DIST_DIFF_PERCENT),
        &s.distance_finite,
        100.0,
    )?;
    line(
        &mut t,
        "II: o(S) infinite, mean |Δo|/o (%)",
        format!("{}", paper::EXP2_INFINITE_MEAN_REL_DIST_DIFF_PERCENT),
        &s.distance_infinite,
        100.0,
    )?;
    line(
        &mut t,
        "III: mean |ΔERR_õ|",
        format!("{}", paper::EXP3_MEAN_ABS_ERR_DIFF),
        &s.err_o_tilde,
        1.0,
    )?;
    line(
        &mut t,
        "IV: mean |ΔERR_S̃|",
        format!("{}", paper::EXP4_MEAN_ABS_ERR_DIFF),
        &s.err_s_tilde,
        1.0,
    )?;
    t.push(vec![
        "V: max |RMSE(Eq. 32) − RMSE(fit)| (mm)".into(),
        format!("{}", paper::EXP5_MAX_RMSE_GAP_MM),
        opt(s.exp5_gap_measured_mm, 1.0, 3),
        "–".into(),
        format!("on exact shifts: {}", opt(s.exp5_gap_exact_mm, 1.0, 3)),
        "–".into(),
    ])?;
    Ok(format!(
        "Every difference between a measurement and the paper's model, split at the exact-ray ground \
         truth (`plenosim camera truth`: real rays from an on-axis point through the main lens and \
         the microlenses, per-view flux centroids, least-squares shift over the measurement's views): \
         **image processing** = measured − exact (decode, refocus on the star's \
         sub-aperture images, focus measure; render noise at 16 spp is below 0.001 px), \
         **optics** = exact − model, itself split into **microlens sampling** (exact − \
         displacement: the views record each ray at its microlens centre, and where the pupil rim \
         cuts a view the position inside the microlens correlates with the view) and \
         **aberrations** (displacement − Eq. 6: spherical and pupil aberration, microlens \
         thickness). o_exact(S) inverts the exact shift (optics term interpolated in 1/o). \
         Means of absolute values; the signed means (image / optics) show which way each term \
         pulls. {estimator}\n\n{}\n\
         Per setup ([points]({}) · [setups]({})):\n\n{}\n![Error budget]({})\n",
        t.to_markdown(),
        report::rel_link(&files.points_csv, out),
        report::rel_link(&files.setups_csv, out),
        setup_table(rows)?.to_markdown(),
        report::rel_link(&files.png, out),
    ))
}
