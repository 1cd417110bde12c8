//! Experiment III (paper Sec. 5.2/5.3, Fig. 14): ERR_õ measured against Eq. 13. The measured
//! shift S for a known distance o (Experiment II data) is turned into a distance with the X = 0
//! model õ(S) (Eq. 10); its relative error (õ(S) − o)/o is compared with Eq. 13.
//!
//! Shared with Experiment IV ([`super::exp4`]): per-setup and pooled mean / population variance of
//! |ERR_measured − ERR_model|; points where either value does not exist are excluded and counted.

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::error::ExperimentError;
use super::exp2::{model_value, range, stats_cells, DiffStats};
use super::report::{self, Curve, Panel, Table};
use crate::model::pertuz::ShiftDistance;
use crate::model::{errors, refocus, ModelError, SpcParams};

/// One setup's data for Experiment III: measured shifts for known distances.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Exp3Setup {
    /// Setup name.
    pub name: String,
    /// The camera.
    pub camera: SpcParams,
    /// Measured shift `s_px` for each ground-truth distance `o_mm`.
    pub measured_shifts: Vec<ShiftDistance>,
}

/// One compared point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ErrPoint {
    /// Ground-truth distance (mm).
    pub o_mm: f64,
    /// Measured relative error (`None` if it does not exist, e.g. õ beyond infinity).
    pub measured: Option<f64>,
    /// Model relative error (`None` at a pole).
    pub model: Option<f64>,
}

/// One setup's result (Experiments III and IV).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ErrRow {
    /// Setup name.
    pub name: String,
    /// Focused at infinity?
    pub infinite_focus: bool,
    /// |measured − model| statistics.
    pub stats: DiffStats,
    /// All points.
    pub points: Vec<ErrPoint>,
}

/// What [`run`] (or `exp4::run`) wrote and computed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ErrReport {
    /// Per-setup rows.
    pub rows: Vec<ErrRow>,
    /// Pooled over all setups.
    pub all: DiffStats,
    /// CSV (one row per setup).
    pub csv_path: PathBuf,
    /// CSV of all points.
    pub points_csv_path: PathBuf,
    /// Markdown summary.
    pub md_path: PathBuf,
    /// Plot.
    pub png_path: PathBuf,
}

/// Static description of one error-validation experiment.
pub(crate) struct ErrExperiment<'a> {
    pub id: &'a str,
    pub title: &'a str,
    pub model_label: &'a str,
    pub paper_note: &'a str,
    pub model: fn(&SpcParams, f64) -> Result<f64, ModelError>,
}

pub(crate) fn row_from_points(name: &str, cam: &SpcParams, points: Vec<ErrPoint>) -> ErrRow {
    let diffs: Vec<f64> = points
        .iter()
        .filter_map(|p| Some(p.measured? - p.model?))
        .collect();
    let excl = points.len() - diffs.len();
    ErrRow {
        name: name.to_string(),
        infinite_focus: cam.is_focused_at_infinity(),
        stats: DiffStats::of(&diffs, excl),
        points,
    }
}

/// Computes one setup's Experiment III row.
pub fn evaluate(setup: &Exp3Setup) -> Result<ErrRow, ExperimentError> {
    super::exp2::check_data(&setup.name, "measured shifts", &setup.measured_shifts)?;
    let cam = &setup.camera;
    let mut points = Vec::new();
    for p in &setup.measured_shifts {
        let o_t = model_value(refocus::distance_x0_mm(cam, p.s_px))?;
        points.push(ErrPoint {
            o_mm: p.o_mm,
            measured: o_t.map(|o_t| (o_t - p.o_mm) / p.o_mm),
            model: model_value(errors::err_o_tilde(cam, p.o_mm))?,
        });
    }
    Ok(row_from_points(&setup.name, cam, points))
}

/// Evaluates all setups and writes `exp3.csv`, `exp3_points.csv`, `exp3.md`, `exp3.png`.
pub fn run(out_dir: &Path, setups: &[Exp3Setup]) -> Result<ErrReport, ExperimentError> {
    let rows = setups.iter().map(evaluate).collect::<Result<Vec<_>, _>>()?;
    let cams: Vec<SpcParams> = setups.iter().map(|s| s.camera).collect();
    write_err_report(
        out_dir,
        &ErrExperiment {
            id: "exp3",
            title: "Experiment III: ERR_õ, measured S with the X = 0 distance model (Eq. 13)",
            model_label: "Eq. 13",
            paper_note: "Paper: mean 0.003, variance 10⁻⁵.",
            model: errors::err_o_tilde,
        },
        rows,
        &cams,
    )
}

/// Writes the CSVs, Markdown and plot of an error-validation experiment.
pub(crate) fn write_err_report(
    out_dir: &Path,
    exp: &ErrExperiment<'_>,
    rows: Vec<ErrRow>,
    cams: &[SpcParams],
) -> Result<ErrReport, ExperimentError> {
    report::ensure_dir(out_dir)?;
    let mut all_diffs = Vec::new();
    let mut excl = 0;
    for r in &rows {
        for p in &r.points {
            match (p.measured, p.model) {
                (Some(a), Some(b)) => all_diffs.push(a - b),
                _ => excl += 1,
            }
        }
    }
    let all = DiffStats::of(&all_diffs, excl);

    let mut t = Table::new(
        exp.id,
        &[
            "setup",
            "focus",
            "n",
            "excluded",
            "mean_abs_diff",
            "var_abs_diff",
            "max_abs_diff",
        ],
    );
    let mut pts = Table::new(
        exp.id,
        &["setup", "o_mm", "lambda", "err_measured", "err_model"],
    );
    let mut panels = Vec::new();
    for (r, cam) in rows.iter().zip(cams) {
        let mut row = vec![
            r.name.clone(),
            if r.infinite_focus { "inf" } else { "finite" }.to_string(),
        ];
        row.extend(stats_cells(&r.stats, 1.0));
        t.push(row)?;
        let o_f = cam.focus_distance_mm()?;
        let lam = |o: f64| if o_f.is_finite() { o / o_f } else { f64::NAN };
        for p in &r.points {
            pts.push(vec![
                r.name.clone(),
                report::fmt_sig(p.o_mm, 8),
                report::fmt_sig(lam(p.o_mm), 6),
                report::fmt_opt(p.measured, 8),
                report::fmt_opt(p.model, 8),
            ])?;
        }
        // x axis: λ for finite focus, o (mm) at infinity.
        let xo = |o: f64| if o_f.is_finite() { o / o_f } else { o };
        let (lo, hi) = range(r.points.iter().map(|p| p.o_mm));
        let samples = (0..=200)
            .map(|k| {
                let o = lo + (hi - lo) * f64::from(k) / 200.0;
                (xo(o), (exp.model)(cam, o).ok())
            })
            .collect();
        panels.push(Panel {
            title: r.name.clone(),
            x_label: if o_f.is_finite() {
                "λ = o / o_f"
            } else {
                "o (mm)"
            }
            .into(),
            y_label: "relative distance error".into(),
            curves: vec![Curve {
                label: exp.model_label.into(),
                rgb: (20, 70, 200),
                samples,
            }],
            points: r
                .points
                .iter()
                .filter_map(|p| Some((xo(p.o_mm), p.measured?)))
                .collect(),
        });
    }
    let csv_path = out_dir.join(format!("{}.csv", exp.id));
    t.write_csv(&csv_path)?;
    let points_csv_path = out_dir.join(format!("{}_points.csv", exp.id));
    pts.write_csv(&points_csv_path)?;
    let png_path = out_dir.join(format!("{}.png", exp.id));
    report::plot_panels(&png_path, exp.title, &panels)?;

    let md_path = out_dir.join(format!("{}.md", exp.id));
    let mut md = format!("# {}\n\n", exp.title);
    md.push_str(&format!(
        "Pooled over all setups: mean |ERR_measured − {}| = {} (variance {}, max {}, n = {}, \
         excluded {}). {}\n\n![{}]({})\n\nPer setup ([CSV]({}), [all points]({})):\n\n",
        exp.model_label,
        report::fmt_opt(all.mean, 3),
        report::fmt_opt(all.var, 3),
        report::fmt_opt(all.max, 3),
        all.n,
        all.n_excluded,
        exp.paper_note,
        exp.id,
        report::rel_link(&png_path, out_dir),
        report::rel_link(&csv_path, out_dir),
        report::rel_link(&points_csv_path, out_dir),
    ));
    md.push_str(&t.to_markdown());
    report::write_atomic(&md_path, md.as_bytes())?;
    Ok(ErrReport {
        rows,
        all,
        csv_path,
        points_csv_path,
        md_path,
        png_path,
    })
}
