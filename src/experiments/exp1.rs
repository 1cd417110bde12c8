//! Experiment I (paper Sec. 5.2/5.3, Figs. 10–11): the exit pupil as the origin of the microlens
//! image centres (MICs). Pure ray tracing, no rendering.
//!
//! 1. **MICs.** A grid of rays leaves the centre of the aperture stop toward the image side, is
//!    traced exactly through the lens surfaces behind the stop and through the thick plano-convex
//!    microlens it meets (spherical front, flat back) to the sensor. The mean sensor hit of each
//!    microlens's rays is its MIC (their spread is reported).
//! 2. **Back-projection.** From every MIC a straight ray is drawn through the microlens centre —
//!    through the rear principal point, continuing with the same direction from the front principal
//!    point (the nodal points of the microlens in air) — toward the main lens.
//! 3. **Convergence.** For the inner 25 %, 50 % and 100 % of microlenses (by distance of their
//!    centre from the axis): the axial position of the minimum RMS blur spot (RMS distance of the
//!    rays from the axis in a plane z = const; its minimum has a closed form, the RMS radius² being
//!    quadratic in z), and the mean / population variance of the rays' axis crossings (the point
//!    of closest approach to the axis).
//!
//! Positions are reported from H_cam, + toward the sensor (like X), beside the paraxial X.

use std::path::{Path, PathBuf};

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::report::{self, fmt_sig, mean_var, Curve, Panel, Table};
use super::setups::{invalid, BuiltSetup, HarnessError};
use crate::optics::trace::{refract, trace_range, NoLog, Ray, TraceOutcome};
use crate::optics::{Direction, NewtonSettings};

/// The subsets of microlenses (fractions of the lenses nearest the axis).
pub const SUBSETS: [f64; 3] = [0.25, 0.5, 1.0];

/// Convergence of one subset of back-projected rays.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Convergence {
    /// Fraction of microlenses (nearest the axis).
    pub fraction: f64,
    /// Rays (microlenses) used.
    pub n: usize,
    /// Minimum-blur-spot position from H_cam (mm, + toward the sensor).
    pub min_blur_z_mm: f64,
    /// RMS blur radius there (mm).
    pub min_blur_rms_mm: f64,
    /// Mean axis crossing from H_cam (mm).
    pub mean_crossing_z_mm: f64,
    /// Population variance of the axis crossings (mm²).
    pub var_crossing_mm2: f64,
}

/// Experiment I for one setup.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Exp1Setup {
    /// Setup name.
    pub name: String,
    /// Paraxial X: exit pupil from H_cam (mm).
    pub x_paraxial_mm: f64,
    /// f_M (mm).
    pub f_main_mm: f64,
    /// Microlenses with a MIC.
    pub n_mics: usize,
    /// Microlenses in the array.
    pub n_microlenses: usize,
    /// Mean over microlenses of the RMS spread of the sensor hits about their MIC (px).
    pub mean_mic_spread_px: f64,
    /// Rays traced from the stop centre.
    pub rays_traced: usize,
    /// Convergence per subset ([`SUBSETS`]).
    pub subsets: Vec<Convergence>,
    /// (z from H_cam, RMS blur radius) curve per subset, for the plot.
    pub blur_curves: Vec<Vec<(f64, f64)>>,
}

/// What [`run`] wrote.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Exp1Report {
    /// Per setup.
    pub setups: Vec<Exp1Setup>,
    /// CSV (one row per setup and subset).
    pub csv_path: PathBuf,
    /// Markdown summary.
    pub md_path: PathBuf,
    /// Plot.
    pub png_path: PathBuf,
}

/// A ray through the thick plano-convex microlens (spherical front at `front_z`, flat back) to
/// the sensor; returns the microlens index and the sensor hit (x, y), lens frame.
fn through_mla_forward(setup: &BuiltSetup, ray: Ray) -> Option<((u32, u32), (f64, f64))> {
    let cam = &setup.camera;
    let placed = cam.mla?;
    let mla = placed.mla;
    let t0 = ray.t_at_z(placed.front_z_mm)?;
    let p0 = ray.at(t0);
    let (i, j) = mla.nearest(p0.x, p0.y)?;
    let (cx, cy) = mla.centre_mm(i, j);
    let radius = mla.front_radius_mm();
    let c3 = DVec3::new(cx, cy, placed.front_z_mm + radius);
    let d = ray.direction.normalize();
    let oc = ray.origin - c3;
    let b = oc.dot(d);
    let disc = b * b - (oc.length_squared() - radius * radius);
    if disc < 0.0 {
        return None;
    }
    let hit = ray.origin + (-b - disc.sqrt()) * d;
    let half = 0.5 * mla.diameter_mm;
    if (hit.x - cx).abs() > half || (hit.y - cy).abs() > half {
        return None;
    }
    let normal = (hit - c3) / radius;
    let d_in = refract(d, normal, 1.0 / mla.n)?;
    let inside = Ray {
        origin: hit,
        direction: d_in,
    };
    let back = inside.at(inside.t_at_z(placed.back_z_mm)?);
    let d_out = refract(d_in, DVec3::Z, mla.n)?;
    let out = Ray {
        origin: back,
        direction: d_out,
    };
    let s = out.at(out.t_at_z(cam.sensor_z_mm)?);
    Some(((i, j), (s.x, s.y)))
}

/// Traces a ray from the stop centre with slopes (ux, uy) through the rear lens group.
fn from_stop(setup: &BuiltSetup, ux: f64, uy: f64) -> Option<Ray> {
    let state = &setup.camera.state;
    let start = state.stop_index + 1;
    let ray = Ray {
        origin: DVec3::new(0.0, 0.0, state.stop_z_mm()),
        direction: DVec3::new(ux, uy, 1.0).normalize(),
    };
    match trace_range(
        state,
        ray,
        start..state.surfaces.len(),
        Direction::Forward,
        NewtonSettings::default(),
        &mut NoLog,
    ) {
        TraceOutcome::Passed(r) => Some(r),
        _ => None,
    }
}

/// Runs Experiment I on one setup with `rays_per_lens` rays per microlens along each axis.
pub fn analyse(setup: &BuiltSetup, rays_per_lens: u32) -> Result<Exp1Setup, HarnessError> {
    let name = setup.spec.name;
    let cam = &setup.camera;
    let placed = cam
        .mla
        .ok_or_else(|| invalid(format!("{name}: experiment I"), "the camera has no MLA"))?;
    let mla = placed.mla;
    let half_w = 0.5 * f64::from(mla.count_x) * mla.d_ml_mm;
    // Height at the MLA per unit slope, from a small-slope trace.
    let u_small = 1e-3;
    let k = from_stop(setup, u_small, 0.0)
        .and_then(|r| r.t_at_z(placed.front_z_mm).map(|t| r.at(t).x))
        .map(|x| x / u_small)
        .filter(|k| k.is_finite() && k.abs() > 1e-9)
        .ok_or_else(|| {
            invalid(
                format!("{name}: experiment I"),
                "axial ray from the stop centre does not reach the MLA",
            )
        })?;
    let u_max = 1.05 * half_w / k.abs();
    let n = (rays_per_lens.max(1) * mla.count_x) as usize;
    let nl = mla.len();
    let cols = mla.count_x as usize;
    let mut sum = vec![(0.0f64, 0.0f64, 0.0f64, 0usize); nl]; // Σx, Σy, Σ(x²+y²), count
    for a in 0..n {
        for b in 0..n {
            let ux = u_max * (2.0 * (a as f64 + 0.5) / n as f64 - 1.0);
            let uy = u_max * (2.0 * (b as f64 + 0.5) / n as f64 - 1.0);
            let Some(r) = from_stop(setup, ux, uy) else {
                continue;
            };
            let Some(((i, j), (x, y))) = through_mla_forward(setup, r) else {
                continue;
            };
            let e = &mut sum[j as usize * cols + i as usize];
            e.0 += x;
            e.1 += y;
            e.2 += x * x + y * y;
            e.3 += 1;
        }
    }
    // Back-projected rays: (centre radius, P_xy(z) = c + (z − z_front)·dir), z lens frame.
    let z_front = placed.front_z_mm;
    let z_rear = placed.front_z_mm + mla.thickness_mm * (1.0 - 1.0 / mla.n);
    let mut rays = Vec::new();
    let mut spreads = Vec::new();
    for j in 0..mla.count_y {
        for i in 0..mla.count_x {
            let e = sum[j as usize * cols + i as usize];
            if e.3 == 0 {
                continue;
            }
            let c = e.3 as f64;
            let (mx, my) = (e.0 / c, e.1 / c);
            spreads.push(((e.2 / c - mx * mx - my * my).max(0.0)).sqrt() / cam.sensor.s_px_mm);
            let (cx, cy) = mla.centre_mm(i, j);
            let dz = z_rear - cam.sensor_z_mm;
            let dir = ((cx - mx) / dz, (cy - my) / dz);
            rays.push(((cx * cx + cy * cy).sqrt(), (cx, cy), dir));
        }
    }
    if rays.len() < 4 {
        return Err(invalid(
            format!("{name}: experiment I"),
            format!(
                "only {} microlenses received rays from the stop centre",
                rays.len()
            ),
        ));
    }
    rays.sort_by(|a, b| a.0.total_cmp(&b.0));
    let h_cam = cam.first_order.h_cam_z_mm;
    let x_par = cam.first_order.x_mm;
    let mut subsets = Vec::new();
    let mut curves = Vec::new();
    for &f in &SUBSETS {
        let m = ((rays.len() as f64 * f).round() as usize).clamp(2, rays.len());
        let sel = &rays[..m];
        // P(z) = A + (z − z_front)·D; r²(z) mean quadratic in w = z − z_front.
        let (mut saa, mut sad, mut sdd) = (0.0, 0.0, 0.0);
        let mut crossings = Vec::new();
        for &(_, (ax, ay), (dx, dy)) in sel {
            saa += ax * ax + ay * ay;
            sad += ax * dx + ay * dy;
            let dd = dx * dx + dy * dy;
            sdd += dd;
            if ax * ax + ay * ay > 1e-12 && dd > 0.0 {
                crossings.push(z_front - (ax * dx + ay * dy) / dd - h_cam);
            }
        }
        let mf = m as f64;
        let w_min = -sad / sdd;
        let r2 = move |w: f64| ((saa + 2.0 * w * sad + w * w * sdd) / mf).max(0.0).sqrt();
        let (mean_c, var_c) = mean_var(&crossings).unwrap_or((f64::NAN, f64::NAN));
        let zmin = z_front + w_min - h_cam;
        subsets.push(Convergence {
            fraction: f,
            n: m,
            min_blur_z_mm: zmin,
            min_blur_rms_mm: r2(w_min),
            mean_crossing_z_mm: mean_c,
            var_crossing_mm2: var_c,
        });
        curves.push(r2);
    }
    // Curves over a window around the exit pupil and the minima.
    let centres: Vec<f64> = subsets
        .iter()
        .map(|s| s.min_blur_z_mm)
        .chain([x_par])
        .collect();
    let lo = centres.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = centres.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let pad = (0.5 * (hi - lo)).max(0.05 * cam.first_order.efl_mm);
    let blur_curves = curves
        .iter()
        .map(|r2| {
            (0..=120)
                .map(|q| {
                    let z = lo - pad + (hi - lo + 2.0 * pad) * f64::from(q) / 120.0;
                    (z, r2(z + h_cam - z_front))
                })
                .collect()
        })
        .collect();
    Ok(Exp1Setup {
        name: name.to_string(),
        x_paraxial_mm: x_par,
        f_main_mm: cam.first_order.efl_mm,
        n_mics: rays.len(),
        n_microlenses: nl,
        mean_mic_spread_px: mean_var(&spreads).map_or(f64::NAN, |m| m.0),
        rays_traced: n * n,
        subsets,
        blur_curves,
    })
}

/// Writes `exp1.csv`, `exp1.md`, `exp1.png` for the analysed setups.
pub fn run(out_dir: &Path, setups: &[Exp1Setup]) -> Result<Exp1Report, HarnessError> {
    report::ensure_dir(out_dir)?;
    let mut t = Table::new(
        "exp1",
        &[
            "setup",
            "f_M_mm",
            "X_paraxial_mm",
            "subset",
            "n_microlenses",
            "min_blur_z_mm",
            "min_blur_minus_X_mm",
            "min_blur_rms_mm",
            "mean_crossing_z_mm",
            "var_crossing_mm2",
            "mic_spread_px",
        ],
    );
    for s in setups {
        for c in &s.subsets {
            t.push(vec![
                s.name.clone(),
                fmt_sig(s.f_main_mm, 6),
                fmt_sig(s.x_paraxial_mm, 5),
                format!("{:.0}%", c.fraction * 100.0),
                c.n.to_string(),
                fmt_sig(c.min_blur_z_mm, 5),
                fmt_sig(c.min_blur_z_mm - s.x_paraxial_mm, 3),
                fmt_sig(c.min_blur_rms_mm, 3),
                fmt_sig(c.mean_crossing_z_mm, 5),
                fmt_sig(c.var_crossing_mm2, 3),
                fmt_sig(s.mean_mic_spread_px, 3),
            ])?;
        }
    }
    let csv_path = out_dir.join("exp1.csv");
    t.write_csv(&csv_path)?;
    let colours = [(200, 60, 20), (20, 140, 60), (20, 70, 200)];
    let panels: Vec<Panel> = setups
        .iter()
        .map(|s| {
            let mut curves: Vec<Curve> = s
                .blur_curves
                .iter()
                .zip(&s.subsets)
                .zip(colours)
                .map(|((c, sub), rgb)| Curve {
                    label: format!("blur, inner {:.0}%", sub.fraction * 100.0),
                    rgb,
                    samples: c.iter().map(|&(z, r)| (z, Some(r))).collect(),
                })
                .collect();
            let y_max = s
                .blur_curves
                .iter()
                .flatten()
                .map(|p| p.1)
                .fold(0.0, f64::max);
            // Vertical markers: the paraxial exit pupil and the mean axis crossing (100 %).
            let vline = |label: &str, rgb, z: f64| Curve {
                label: label.to_string(),
                rgb,
                samples: vec![(z, Some(0.0)), (z, Some(y_max))],
            };
            curves.push(vline(
                "exit pupil (paraxial X)",
                (240, 150, 0),
                s.x_paraxial_mm,
            ));
            if let Some(c) = s
                .subsets
                .last()
                .filter(|c| c.mean_crossing_z_mm.is_finite())
            {
                curves.push(vline("mean axis crossing", (0, 0, 0), c.mean_crossing_z_mm));
            }
            Panel {
                title: s.name.clone(),
                x_label: "z from H_cam (mm)".into(),
                y_label: "RMS blur radius (mm)".into(),
                curves,
                points: Vec::new(),
            }
        })
        .collect();
    let png_path = out_dir.join("exp1.png");
    report::plot_panels(
        &png_path,
        "Experiment I: rays back from the MICs through the microlens centres",
        &panels,
    )?;
    let md_path = out_dir.join("exp1.md");
    let mut md = String::from("# Experiment I: MICs and the exit pupil\n\n");
    md.push_str(
        "MICs are the mean sensor hits of ray bundles from the aperture-stop centre, traced exactly \
         through the rear lens group and the thick microlenses. Rays from the MICs through the \
         microlens centres (nodal points) converge near the exit pupil, not near H_cam (z = 0): \
         positions are from H_cam, + toward the sensor, beside the paraxial X. Vertical lines in the \
         plot: the paraxial exit pupil (orange) and the mean axis crossing of all rays (black).\n\n",
    );
    md.push_str(&format!(
        "![Experiment I]({}) · [CSV]({})\n\n",
        report::rel_link(&png_path, out_dir),
        report::rel_link(&csv_path, out_dir)
    ));
    md.push_str(&t.to_markdown());
    report::write_atomic(&md_path, md.as_bytes())?;
    Ok(Exp1Report {
        setups: setups.to_vec(),
        csv_path,
        md_path,
        png_path,
    })
}
