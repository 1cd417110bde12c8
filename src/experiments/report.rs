//! Small shared helpers for experiment outputs: [`Table`] (CSV and Markdown from one definition),
//! number formatting, and whole-or-nothing file writes (a temporary file renamed into place, so an
//! interrupted run never leaves a half-written result that a restart would mistake for finished).

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

use super::error::ExperimentError;

/// A rectangular table of strings with a name and column headers.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    /// Name used in error messages (e.g. `"fig5"`).
    pub name: String,
    /// Column headers.
    pub headers: Vec<String>,
    /// Rows, each with `headers.len()` cells.
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// An empty table with these headers.
    pub fn new(name: &str, headers: &[&str]) -> Self {
        Self {
            name: name.to_string(),
            headers: headers.iter().map(|h| h.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row; an error if its length differs from the header's.
    pub fn push(&mut self, row: Vec<String>) -> Result<(), ExperimentError> {
        if row.len() != self.headers.len() {
            return Err(ExperimentError::Table {
                table: self.name.clone(),
                reason: format!(
                    "row {} has {} cells, the header has {}",
                    self.rows.len(),
                    row.len(),
                    self.headers.len()
                ),
            });
        }
        self.rows.push(row);
        Ok(())
    }

    /// RFC 4180 CSV (cells with commas, quotes or newlines are quoted), `\n` line ends.
    pub fn to_csv(&self) -> String {
        let mut s = String::new();
        for row in std::iter::once(&self.headers).chain(&self.rows) {
            let cells: Vec<String> = row.iter().map(|c| csv_cell(c)).collect();
            s.push_str(&cells.join(","));
            s.push('\n');
        }
        s
    }

    /// A GitHub-flavoured Markdown table (`|` in cells escaped).
    pub fn to_markdown(&self) -> String {
        let esc = |c: &String| c.replace('|', "\\|");
        let mut s = String::new();
        let _ = writeln!(
            s,
            "| {} |",
            self.headers.iter().map(esc).collect::<Vec<_>>().join(" | ")
        );
        let _ = writeln!(s, "|{}|", vec!["---"; self.headers.len()].join("|"));
        for row in &self.rows {
            let _ = writeln!(
                s,
                "| {} |",
                row.iter().map(esc).collect::<Vec<_>>().join(" | ")
            );
        }
        s
    }

    /// Writes [`Table::to_csv`] to `path` whole or not at all.
    pub fn write_csv(&self, path: &Path) -> Result<(), ExperimentError> {
        write_atomic(path, self.to_csv().as_bytes())
    }
}

fn csv_cell(c: &str) -> String {
    if c.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", c.replace('"', "\"\""))
    } else {
        c.to_string()
    }
}

/// `v` with `sig` significant digits (plain or exponent notation, whichever reads better);
/// non-finite values as `""` (an empty CSV cell / blank Markdown cell, e.g. at a pole).
pub fn fmt_sig(v: f64, sig: usize) -> String {
    if !v.is_finite() {
        return String::new();
    }
    if v == 0.0 {
        return "0".into();
    }
    let sig = sig.max(1);
    let mag = v.abs().log10().floor() as i32;
    if (-4..=6).contains(&mag) {
        let decimals = (sig as i32 - 1 - mag).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.prec$e}", prec = sig - 1)
    }
}

/// Formats an optional value with [`fmt_sig`]; `None` (e.g. a pole) is an empty cell.
pub fn fmt_opt(v: Option<f64>, sig: usize) -> String {
    v.map_or_else(String::new, |v| fmt_sig(v, sig))
}

/// Creates `dir` and its parents.
pub fn ensure_dir(dir: &Path) -> Result<(), ExperimentError> {
    fs::create_dir_all(dir).map_err(|source| ExperimentError::Io {
        path: dir.to_path_buf(),
        source,
    })
}

/// Writes `bytes` to `path` whole or not at all ([`crate::fsutil::write_atomic`]): `path` is either
/// the complete new content or untouched.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ExperimentError> {
    crate::fsutil::write_atomic(path, bytes).map_err(|source| ExperimentError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Writes a plot drawn on `canvas` as PNG to `path`, whole or not at all.
pub fn write_png(path: &Path, canvas: &crate::plot::Canvas) -> Result<(), ExperimentError> {
    canvas
        .write_png(path)
        .map_err(|source| ExperimentError::Io {
            path: path.to_path_buf(),
            source,
        })
}

/// `path` relative to `base` when it lies under it (for Markdown links), else `path` itself.
pub fn rel_link(path: &Path, base: &Path) -> String {
    path.strip_prefix(base)
        .unwrap_or(path)
        .to_string_lossy()
        .replace('\\', "/")
}

/// One Markdown link `[NAME](PATH)` per file, PATH relative to `base` (see [`rel_link`]).
pub fn file_links(files: &[PathBuf], base: &Path) -> Vec<String> {
    files
        .iter()
        .map(|f| {
            format!(
                "[{}]({})",
                f.file_name()
                    .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
                rel_link(f, base)
            )
        })
        .collect()
}

/// Splits a sampled curve into drawable segments: a `None` value (a pole) ends a segment, and a
/// value outside `[y_min, y_max]` is clamped to the edge and ends the segment, so a plot neither
/// joins across a pole nor draws outside its axes.
pub fn clipped_segments(
    points: impl IntoIterator<Item = (f64, Option<f64>)>,
    y_min: f64,
    y_max: f64,
) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut seg: Vec<(f64, f64)> = Vec::new();
    for (x, v) in points {
        match v {
            Some(v) if v.is_finite() && (y_min..=y_max).contains(&v) => seg.push((x, v)),
            Some(v) if v.is_finite() => {
                seg.push((x, v.clamp(y_min, y_max)));
                out.push(std::mem::take(&mut seg));
            }
            _ => out.push(std::mem::take(&mut seg)),
        }
    }
    out.push(seg);
    out.retain(|s| s.len() > 1);
    out
}

/// Mean and (population) variance of `values`; `None` for an empty slice.
pub fn mean_var(values: &[f64]) -> Option<(f64, f64)> {
    if values.is_empty() {
        return None;
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
    Some((mean, var))
}

/// One model curve of a [`Panel`]: samples (x, y or `None` at a pole), colour and legend label.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// Legend label.
    pub label: String,
    /// RGB colour.
    pub rgb: (u8, u8, u8),
    /// Samples; `None` breaks the line.
    pub samples: Vec<(f64, Option<f64>)>,
}

/// One panel of [`plot_panels`]: model curves and measured points on linear axes.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    /// Panel caption.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Model curves.
    pub curves: Vec<Curve>,
    /// Measured points.
    pub points: Vec<(f64, f64)>,
}

/// Draws `panels` in a grid (at most 5 columns) with a title line, to `path` (PNG), whole or not
/// at all. Axis ranges cover the points and curves (curves clipped to the points' y range padded
/// by 15 % when there are points).
pub fn plot_panels(path: &Path, title: &str, panels: &[Panel]) -> Result<(), ExperimentError> {
    use plotters::prelude::*;
    let perr = |e: &dyn std::fmt::Display| ExperimentError::Plot {
        path: path.to_path_buf(),
        reason: e.to_string(),
    };
    let n = panels.len().max(1);
    let cols = n.min(5);
    let nrows = n.div_ceil(cols);
    let mut canvas = crate::plot::Canvas::new((380 * cols as u32, 330 * nrows as u32 + 40));
    {
        let root = canvas.backend().into_drawing_area();
        root.fill(&WHITE).map_err(|e| perr(&e))?;
        let (top, body) = root.split_vertically(40);
        top.draw(&Text::new(title, (10, 10), ("sans-serif", 18)))
            .map_err(|e| perr(&e))?;
        for (panel, area) in panels.iter().zip(body.split_evenly((nrows, cols)).iter()) {
            let curve_pts = || {
                panel
                    .curves
                    .iter()
                    .flat_map(|c| c.samples.iter().filter_map(|&(x, y)| y.map(|y| (x, y))))
            };
            let fin = |v: &(f64, f64)| v.0.is_finite() && v.1.is_finite();
            let (xs, ys): (Vec<f64>, Vec<f64>) = if panel.points.is_empty() {
                curve_pts().filter(fin).unzip()
            } else {
                let (px, py): (Vec<f64>, Vec<f64>) =
                    panel.points.iter().copied().filter(fin).unzip();
                let cx: Vec<f64> = curve_pts().filter(fin).map(|p| p.0).collect();
                (px.into_iter().chain(cx).collect(), py)
            };
            let lo_hi = |v: &[f64]| {
                let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                if lo.is_finite() && hi.is_finite() {
                    let pad = ((hi - lo) * 0.15).max(1e-9 * (1.0 + hi.abs()));
                    (lo - pad, hi + pad)
                } else {
                    (0.0, 1.0)
                }
            };
            let ((x0, x1), (y0, y1)) = (lo_hi(&xs), lo_hi(&ys));
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.title, ("sans-serif", 17))
                .margin(8)
                .x_label_area_size(35)
                .y_label_area_size(62)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(|e| perr(&e))?;
            chart
                .configure_mesh()
                .x_desc(panel.x_label.as_str())
                .y_desc(panel.y_label.as_str())
                .x_labels(6)
                .y_labels(8)
                .x_label_formatter(&|v| axis_label(*v))
                .y_label_formatter(&|v| axis_label(*v))
                .label_style(("sans-serif", 13))
                .axis_desc_style(("sans-serif", 14))
                .light_line_style(RGBColor(238, 238, 238))
                .draw()
                .map_err(|e| perr(&e))?;
            for c in &panel.curves {
                let color = RGBColor(c.rgb.0, c.rgb.1, c.rgb.2);
                let mut first = true;
                for seg in clipped_segments(c.samples.iter().copied(), y0, y1) {
                    let s = chart
                        .draw_series(LineSeries::new(seg, color.stroke_width(2)))
                        .map_err(|e| perr(&e))?;
                    if first {
                        s.label(c.label.as_str()).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                        });
                        first = false;
                    }
                }
            }
            if !panel.points.is_empty() {
                chart
                    .draw_series(
                        panel
                            .points
                            .iter()
                            .filter(|p| fin(p))
                            .map(|&p| Circle::new(p, 3, BLACK.mix(0.7).filled())),
                    )
                    .map_err(|e| perr(&e))?
                    .label("measured")
                    .legend(|(x, y)| Circle::new((x + 9, y), 3, BLACK.mix(0.7).filled()));
            }
            if !panel.curves.is_empty() || !panel.points.is_empty() {
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK.mix(0.3))
                    .label_font(("sans-serif", 13))
                    .draw()
                    .map_err(|e| perr(&e))?;
            }
        }
        root.present().map_err(|e| perr(&e))?;
    }
    write_png(path, &canvas)
}

/// Compact axis tick label: integers for |v| ≥ 1000, else 3 significant digits.
fn axis_label(v: f64) -> String {
    if v.abs() >= 1000.0 && v.abs() < 1e7 {
        format!("{v:.0}")
    } else if v.abs() < 1e-12 {
        "0".into()
    } else {
        let s = fmt_sig(v, 3);
        if s.contains('.') && !s.contains('e') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    }
}
