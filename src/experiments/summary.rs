//! `REPORT.md`: one page linking every experiment's outputs, with the paper's published summary
//! figures ([`super::paper`]) beside ours.

use std::path::{Path, PathBuf};

use super::error::ExperimentError;
use super::exp2::Exp2Report;
use super::exp3::ErrReport;
use super::exp5::Exp5Report;
use super::fig5::Fig5Report;
use super::paper;
use super::report::{self, fmt_opt, fmt_sig, Table};

/// What went into a run; any part may be missing (not run, or failed).
#[derive(Debug, Clone, Default)]
pub struct ReproduceSummary<'a> {
    /// Title line (e.g. `"plenosim reproduce --quick"`).
    pub title: String,
    /// Fig. 5 curves.
    pub fig5: Option<&'a Fig5Report>,
    /// Experiment II.
    pub exp2: Option<&'a Exp2Report>,
    /// Experiment III.
    pub exp3: Option<&'a ErrReport>,
    /// Experiment IV.
    pub exp4: Option<&'a ErrReport>,
    /// Experiment V.
    pub exp5: Option<&'a Exp5Report>,
    /// Further sections (title, Markdown body), e.g. Experiment I or speed/accuracy charts.
    pub extra_sections: Vec<(String, String)>,
}

/// The "paper vs ours" table: one row per published figure, ours where the run produced it.
pub fn comparison_table(s: &ReproduceSummary<'_>) -> Result<Table, ExperimentError> {
    let mut t = Table::new(
        "comparison",
        &["experiment", "quantity", "paper", "ours", "unit"],
    );
    let pct = |v: Option<f64>| v.map(|v| v * 100.0);
    let pct2 = |v: Option<f64>| v.map(|v| v * 1e4);
    let e2 = s.exp2;
    let worst_shift = e2.and_then(|r| {
        r.rows
            .iter()
            .filter_map(|row| row.shift.mean)
            .reduce(f64::max)
    });
    let worst_dist = e2.and_then(|r| {
        r.rows
            .iter()
            .filter_map(|row| row.distance_rel.mean)
            .reduce(f64::max)
    });
    let exp5_gap = s.exp5.and_then(|r| {
        r.rows
            .iter()
            .filter_map(|row| Some((row.ours_rmse_mm? - row.fitted.rmse_mm).abs()))
            .reduce(f64::max)
    });
    let ours = |key: &str| -> Option<f64> {
        match key {
            "exp2_shift_mean" => e2.and_then(|r| r.shift_all.mean),
            "exp2_shift_var" => e2.and_then(|r| r.shift_all.var),
            "exp2_worst_shift_mean" => worst_shift,
            "exp2_finite_dist_mean" => pct(e2.and_then(|r| r.distance_rel_finite.mean)),
            "exp2_finite_dist_var" => pct2(e2.and_then(|r| r.distance_rel_finite.var)),
            "exp2_inf_dist_mean" => pct(e2.and_then(|r| r.distance_rel_infinite.mean)),
            "exp2_inf_dist_var" => pct2(e2.and_then(|r| r.distance_rel_infinite.var)),
            "exp2_worst_dist_mean" => pct(worst_dist),
            "exp3_mean" => s.exp3.and_then(|r| r.all.mean),
            "exp3_var" => s.exp3.and_then(|r| r.all.var),
            "exp4_mean" => s.exp4.and_then(|r| r.all.mean),
            "exp4_var" => s.exp4.and_then(|r| r.all.var),
            "exp5_max_rmse_gap" => exp5_gap,
            _ => None,
        }
    };
    for p in paper::PUBLISHED {
        let o = ours(p.key);
        t.push(vec![
            p.experiment.to_string(),
            p.quantity.to_string(),
            fmt_sig(p.value, 3),
            fmt_opt(o, 3),
            p.unit.to_string(),
        ])?;
    }
    Ok(t)
}

/// Writes `out_dir/REPORT.md` and returns its path.
pub fn write_report_md(
    out_dir: &Path,
    s: &ReproduceSummary<'_>,
) -> Result<PathBuf, ExperimentError> {
    report::ensure_dir(out_dir)?;
    let link = |p: &Path| report::rel_link(p, out_dir);
    let mut md = format!(
        "# {}\n\n",
        if s.title.is_empty() {
            "plenosim report"
        } else {
            &s.title
        }
    );
    md.push_str(
        "Reproduction of Michels et al., \"Mind the Exit Pupil Gap\" (Sensors 2024). The paper's \
         published summary figures beside ours (variances of percentages in %²; the paper prints %):\n\n",
    );
    md.push_str(&comparison_table(s)?.to_markdown());
    md.push('\n');
    if let Some(r) = s.fig5 {
        md.push_str(&format!(
            "## Fig. 5: error models\n\n[summary]({}) · [data]({})\n\n![Fig. 5]({})\n\n",
            link(&r.md_path),
            link(&r.csv_path),
            link(&r.png_path)
        ));
    }
    if let Some(r) = s.exp2 {
        md.push_str(&format!(
            "## Experiment II: S(o) and o(S)\n\n[summary]({}) · [data]({})\n\n![S(o)]({}) ![o(S)]({})\n\n",
            link(&r.md_path),
            link(&r.csv_path),
            link(&r.shift_png_path),
            link(&r.distance_png_path)
        ));
    }
    for (name, r) in [("III: ERR_õ", s.exp3), ("IV: ERR_S̃", s.exp4)] {
        if let Some(r) = r {
            md.push_str(&format!(
                "## Experiment {name}\n\n[summary]({}) · [per setup]({}) · [points]({})\n\n![{name}]({})\n\n",
                link(&r.md_path),
                link(&r.csv_path),
                link(&r.points_csv_path),
                link(&r.png_path)
            ));
        }
    }
    if let Some(r) = s.exp5 {
        md.push_str(&format!(
            "## Experiment V: Table 2\n\n[summary]({}) · [data]({})\n\n![Exp. V]({})\n\n",
            link(&r.md_path),
            link(&r.csv_path),
            link(&r.png_path)
        ));
        md.push_str(&super::exp5::table2(&r.rows)?.to_markdown());
        md.push('\n');
    }
    for (title, body) in &s.extra_sections {
        md.push_str(&format!("## {title}\n\n{body}\n\n"));
    }
    let path = out_dir.join("REPORT.md");
    report::write_atomic(&path, md.as_bytes())?;
    Ok(path)
}
