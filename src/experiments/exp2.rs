//! Experiment II (paper Sec. 5.2/5.3, Figs. 12–13): measured shifts S against Eq. 6 for known
//! distances, and measured distances against Eq. 7 for preset shifts.
//!
//! Inputs are the measurements (from the refocus search); this module turns them into statistics,
//! CSV, Markdown and plots. Statistics are over the absolute differences: mean and population
//! variance, per setup and pooled over all points (finite and infinite focus separately for the
//! distances, as in the paper). A point whose model value does not exist (a pole, or beyond
//! infinity) is excluded and counted.

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::error::ExperimentError;
use super::report::{self, mean_var, Curve, Panel, Table};
use crate::model::pertuz::ShiftDistance;
use crate::model::{refocus, ModelError, SpcParams};

/// One setup's Experiment II measurements.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Exp2Setup {
    /// Setup name.
    pub name: String,
    /// The camera.
    pub camera: SpcParams,
    /// Measured shift `s_px` for each ground-truth distance `o_mm`.
    pub measured_shifts: Vec<ShiftDistance>,
    /// Measured distance `o_mm` for each preset shift `s_px`.
    pub measured_distances: Vec<ShiftDistance>,
}

/// Statistics of one comparison.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DiffStats {
    /// Points compared.
    pub n: usize,
    /// Points excluded because the model has no value there.
    pub n_excluded: usize,
    /// Mean absolute difference (`None` if `n == 0`).
    pub mean: Option<f64>,
    /// Population variance of the absolute differences.
    pub var: Option<f64>,
    /// Largest absolute difference.
    pub max: Option<f64>,
}

impl DiffStats {
    /// Statistics of `diffs` (absolute values taken here).
    pub fn of(diffs: &[f64], n_excluded: usize) -> Self {
        let abs: Vec<f64> = diffs.iter().map(|d| d.abs()).collect();
        let mv = mean_var(&abs);
        Self {
            n: abs.len(),
            n_excluded,
            mean: mv.map(|m| m.0),
            var: mv.map(|m| m.1),
            max: abs.iter().copied().reduce(f64::max),
        }
    }
}

/// One setup's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Exp2Row {
    /// Setup name.
    pub name: String,
    /// Focused at infinity?
    pub infinite_focus: bool,
    /// |S_measured − S(o)| (px).
    pub shift: DiffStats,
    /// |o_measured − o(S)| / o(S) (fraction, not %).
    pub distance_rel: DiffStats,
    /// Signed S_measured − S(o) per point (px), `None` where excluded.
    pub shift_diffs_px: Vec<Option<f64>>,
    /// Signed (o_measured − o(S))/o(S) per point, `None` where excluded.
    pub distance_rel_diffs: Vec<Option<f64>>,
}

/// What [`run`] wrote and computed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Exp2Report {
    /// Per-setup rows.
    pub rows: Vec<Exp2Row>,
    /// Shift differences pooled over all setups (px).
    pub shift_all: DiffStats,
    /// Relative distance differences pooled over finite-focus setups.
    pub distance_rel_finite: DiffStats,
    /// Relative distance differences pooled over infinite-focus setups.
    pub distance_rel_infinite: DiffStats,
    /// CSV (one row per setup).
    pub csv_path: PathBuf,
    /// Markdown summary.
    pub md_path: PathBuf,
    /// S vs o plot (Eq. 6).
    pub shift_png_path: PathBuf,
    /// o vs S plot (Eq. 7).
    pub distance_png_path: PathBuf,
}

/// `Ok(Some(v))`, `Ok(None)` where the model has no value (pole / out of domain), `Err` otherwise.
pub(crate) fn model_value(r: Result<f64, ModelError>) -> Result<Option<f64>, ExperimentError> {
    match r {
        Ok(v) => Ok(Some(v)),
        Err(ModelError::Pole { .. } | ModelError::OutOfDomain { .. }) => Ok(None),
        Err(e) => Err(e.into()),
    }
}

pub(crate) fn check_data(
    setup: &str,
    what: &str,
    data: &[ShiftDistance],
) -> Result<(), ExperimentError> {
    for (i, p) in data.iter().enumerate() {
        if !p.s_px.is_finite() || !p.o_mm.is_finite() {
            return Err(ExperimentError::Table {
                table: format!("{setup}: {what}"),
                reason: format!("point {i} is not finite (S = {}, o = {})", p.s_px, p.o_mm),
            });
        }
    }
    Ok(())
}

/// Computes one setup's statistics.
pub fn evaluate(setup: &Exp2Setup) -> Result<Exp2Row, ExperimentError> {
    check_data(&setup.name, "measured shifts", &setup.measured_shifts)?;
    check_data(&setup.name, "measured distances", &setup.measured_distances)?;
    let cam = &setup.camera;
    let mut shift_diffs = Vec::new();
    for p in &setup.measured_shifts {
        shift_diffs.push(model_value(refocus::shift_px(cam, p.o_mm))?.map(|s| p.s_px - s));
    }
    let mut dist_diffs = Vec::new();
    for p in &setup.measured_distances {
        dist_diffs.push(model_value(refocus::distance_mm(cam, p.s_px))?.map(|o| (p.o_mm - o) / o));
    }
    let stats = |d: &[Option<f64>]| {
        let v: Vec<f64> = d.iter().flatten().copied().collect();
        DiffStats::of(&v, d.len() - v.len())
    };
    Ok(Exp2Row {
        name: setup.name.clone(),
        infinite_focus: cam.is_focused_at_infinity(),
        shift: stats(&shift_diffs),
        distance_rel: stats(&dist_diffs),
        shift_diffs_px: shift_diffs,
        distance_rel_diffs: dist_diffs,
    })
}

fn pooled<'a>(rows: impl Iterator<Item = &'a [Option<f64>]>) -> DiffStats {
    let mut v = Vec::new();
    let mut excl = 0;
    for d in rows {
        v.extend(d.iter().flatten().copied());
        excl += d.iter().filter(|x| x.is_none()).count();
    }
    DiffStats::of(&v, excl)
}

/// Formats `DiffStats` cells: n, excluded, mean, variance, max (values × `scale`, the variance
/// × `scale`²).
pub(crate) fn stats_cells(s: &DiffStats, scale: f64) -> Vec<String> {
    let f = |v: Option<f64>| report::fmt_opt(v.map(|x| x * scale), 3);
    vec![
        s.n.to_string(),
        s.n_excluded.to_string(),
        f(s.mean),
        report::fmt_opt(s.var.map(|x| x * scale * scale), 3),
        f(s.max),
    ]
}

/// Evaluates all setups and writes `exp2.csv`, `exp2.md`, `exp2_shift.png`, `exp2_distance.png`.
pub fn run(out_dir: &Path, setups: &[Exp2Setup]) -> Result<Exp2Report, ExperimentError> {
    report::ensure_dir(out_dir)?;
    let rows = setups.iter().map(evaluate).collect::<Result<Vec<_>, _>>()?;
    let shift_all = pooled(rows.iter().map(|r| r.shift_diffs_px.as_slice()));
    let distance_rel_finite = pooled(
        rows.iter()
            .filter(|r| !r.infinite_focus)
            .map(|r| r.distance_rel_diffs.as_slice()),
    );
    let distance_rel_infinite = pooled(
        rows.iter()
            .filter(|r| r.infinite_focus)
            .map(|r| r.distance_rel_diffs.as_slice()),
    );

    let mut t = Table::new(
        "exp2",
        &[
            "setup",
            "focus",
            "n_S",
            "excl_S",
            "mean_abs_dS_px",
            "var_abs_dS_px2",
            "max_abs_dS_px",
            "n_o",
            "excl_o",
            "mean_rel_do_pct",
            "var_rel_do_pct2",
            "max_rel_do_pct",
        ],
    );
    for r in &rows {
        let mut row = vec![
            r.name.clone(),
            if r.infinite_focus { "inf" } else { "finite" }.to_string(),
        ];
        row.extend(stats_cells(&r.shift, 1.0));
        row.extend(stats_cells(&r.distance_rel, 100.0));
        t.push(row)?;
    }
    let csv_path = out_dir.join("exp2.csv");
    t.write_csv(&csv_path)?;

    let shift_png_path = out_dir.join("exp2_shift.png");
    let distance_png_path = out_dir.join("exp2_distance.png");
    let mut shift_panels = Vec::new();
    let mut dist_panels = Vec::new();
    for s in setups {
        let cam = &s.camera;
        let (o_lo, o_hi) = range(s.measured_shifts.iter().map(|p| p.o_mm));
        let samples = (0..=200)
            .map(|k| {
                let o = o_lo + (o_hi - o_lo) * f64::from(k) / 200.0;
                (o, refocus::shift_px(cam, o).ok())
            })
            .collect();
        shift_panels.push(Panel {
            title: s.name.clone(),
            x_label: "o (mm)".into(),
            y_label: "S (px)".into(),
            curves: vec![Curve {
                label: "Eq. 6".into(),
                rgb: (20, 70, 200),
                samples,
            }],
            points: s.measured_shifts.iter().map(|p| (p.o_mm, p.s_px)).collect(),
        });
        let (s_lo, s_hi) = range(s.measured_distances.iter().map(|p| p.s_px));
        let samples = (0..=200)
            .map(|k| {
                let sh = s_lo + (s_hi - s_lo) * f64::from(k) / 200.0;
                (sh, refocus::distance_mm(cam, sh).ok())
            })
            .collect();
        dist_panels.push(Panel {
            title: s.name.clone(),
            x_label: "S (px)".into(),
            y_label: "o (mm)".into(),
            curves: vec![Curve {
                label: "Eq. 7".into(),
                rgb: (20, 70, 200),
                samples,
            }],
            points: s
                .measured_distances
                .iter()
                .map(|p| (p.s_px, p.o_mm))
                .collect(),
        });
    }
    report::plot_panels(
        &shift_png_path,
        "Experiment II: measured S for known o vs Eq. 6",
        &shift_panels,
    )?;
    report::plot_panels(
        &distance_png_path,
        "Experiment II: measured o for preset S vs Eq. 7",
        &dist_panels,
    )?;

    let md_path = out_dir.join("exp2.md");
    let mut md = String::from("# Experiment II: S(o) (Eq. 6) and o(S) (Eq. 7)\n\n");
    md.push_str(&format!(
        "Pooled over all setups: mean |S_meas − S(o)| = {} px (variance {}, n = {}, excluded {}). \
         Relative distance differences |o_meas − o(S)|/o(S): finite focus mean {} % (variance {} %², \
         n = {}), infinite focus mean {} % (variance {} %², n = {}). Paper: 0.008 px (0.0026); \
         0.13 % (2·10⁻⁵) finite, 0.72 % (0.01) infinite.\n\n",
        report::fmt_opt(shift_all.mean, 3),
        report::fmt_opt(shift_all.var, 3),
        shift_all.n,
        shift_all.n_excluded,
        report::fmt_opt(distance_rel_finite.mean.map(|v| v * 100.0), 3),
        report::fmt_opt(distance_rel_finite.var.map(|v| v * 1e4), 3),
        distance_rel_finite.n,
        report::fmt_opt(distance_rel_infinite.mean.map(|v| v * 100.0), 3),
        report::fmt_opt(distance_rel_infinite.var.map(|v| v * 1e4), 3),
        distance_rel_infinite.n,
    ));
    md.push_str(&format!(
        "![S vs o]({}) ![o vs S]({})\n\nPer setup ([CSV]({})):\n\n",
        report::rel_link(&shift_png_path, out_dir),
        report::rel_link(&distance_png_path, out_dir),
        report::rel_link(&csv_path, out_dir),
    ));
    md.push_str(&t.to_markdown());
    report::write_atomic(&md_path, md.as_bytes())?;
    Ok(Exp2Report {
        rows,
        shift_all,
        distance_rel_finite,
        distance_rel_infinite,
        csv_path,
        md_path,
        shift_png_path,
        distance_png_path,
    })
}

/// (min, max) of finite values, widened if degenerate; (0, 1) if none.
pub(crate) fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in v.filter(|x| x.is_finite()) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo <= 0.0 {
        let w = 0.05 * lo.abs().max(1.0);
        return (lo - w, hi + w);
    }
    (lo, hi)
}
