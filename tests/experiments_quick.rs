//! `reproduce --quick` end to end: renders, decodes and measures the two quick setups, and checks
//! the measured values against the paper's models (independent of the measurement: Eq. 6, Eqs. 13
//! and 15, Eq. 32 vs Pertuz et al.). Also checks that a restart loads the cached measurements.
use std::path::PathBuf;

use glam::DVec3;
use plenosim::camera::config::prepare_lens;
use plenosim::camera::FocusSetting;
use plenosim::experiments::reproduce::{reproduce, ReproduceOptions, Scale};
use plenosim::model::refocus;
use plenosim::optics::file::load_lens_any;
use plenosim::optics::focus::{object_z, FocusTarget};
use plenosim::optics::trace::trace;
use plenosim::optics::{Direction, Ray};

/// Best-RMS-focus offset (mm, + toward the sensor) of the Sironar-N at f/5.6 focused at 500 mm from
/// its paraxial image plane: an exact on-axis fan over the pupil, area-weighted, scanned along z.
fn sironar_best_focus_offset_mm() -> f64 {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let lens = load_lens_any(&root.join("lenses/rodenstock-sironar-n-100mm-f5.6.toml")).unwrap();
    let (_, state, fo) = prepare_lens(lens, 5.6, FocusSetting::Distance(500.0), None, 5.0).unwrap();
    let zo = object_z(&state, FocusTarget::FromHScene(500.0))
        .unwrap()
        .unwrap();
    let object = DVec3::new(0.0, 0.0, zo);
    let rays: Vec<(f64, Ray)> = (1..40)
        .filter_map(|k| {
            let r = k as f64 / 40.0;
            let pupil = DVec3::new(0.0, r * fo.entrance_pupil_radius_mm, fo.entrance_pupil_z_mm);
            let out =
                trace(&state, Ray::new(object, pupil - object), Direction::Forward).passed()?;
            Some((r, out))
        })
        .collect();
    let zi = state.image_plane_z_mm();
    (-1000..=1000)
        .map(|i| {
            let dz = i as f64 * 0.001;
            let ms: f64 = rays
                .iter()
                .map(|(w, ray)| w * ray.at(ray.t_at_z(zi + dz).unwrap()).y.powi(2))
                .sum();
            (ms, dz)
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .unwrap()
        .1
}

#[test]
fn quick_run_measures_the_models() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let out = tempfile::tempdir().unwrap();
    let opts = ReproduceOptions::new(Scale::Quick, out.path().to_path_buf(), root.join("lenses"));
    let r = reproduce(&opts, &|l| eprintln!("{l}")).expect("quick run");
    assert!(r.skipped.is_empty(), "skipped: {:?}", r.skipped);
    assert_eq!(r.measurements.len(), 2);

    // Sign: the nearest target (o < o_f) has S > 0, the farthest S < 0 (paper convention).
    for m in &r.measurements {
        let first = m
            .measured_shifts
            .iter()
            .min_by(|a, b| a.o_mm.total_cmp(&b.o_mm))
            .unwrap();
        let last = m
            .measured_shifts
            .iter()
            .max_by(|a, b| a.o_mm.total_cmp(&b.o_mm))
            .unwrap();
        assert!(
            first.s_px > 0.2 && last.s_px < -0.2,
            "{}: {first:?} {last:?}",
            m.name
        );
        for p in &m.measured_shifts {
            let s = refocus::shift_px(&m.params, p.o_mm).unwrap();
            println!(
                "{}: o {:.1} mm S_meas {:+.4} S(o) {:+.4} diff {:+.4}",
                m.name,
                p.o_mm,
                p.s_px,
                s,
                p.s_px - s
            );
        }
    }
    // Every check is evaluated and printed before the test fails, so one run shows all numbers.
    let mut failures = Vec::new();
    let e2 = r.exp2.as_ref().unwrap();
    for row in &e2.rows {
        let mean = row.shift.mean.unwrap();
        println!(
            "{}: mean |ΔS| {mean:.4} px, max {:.4}; mean |Δo|/o {:.4} %",
            row.name,
            row.shift.max.unwrap(),
            row.distance_rel.mean.unwrap_or(f64::NAN) * 100.0
        );
        if mean >= 0.05 {
            failures.push(format!("{}: mean |S_meas − S(o)| = {mean} px", row.name));
        }
    }
    for (label, rep) in [
        ("III", r.exp3.as_ref().unwrap()),
        ("IV", r.exp4.as_ref().unwrap()),
    ] {
        for row in &rep.rows {
            println!(
                "Exp. {label} {}: n {} excl {} mean |ΔERR| {:?}",
                row.name, row.stats.n, row.stats.n_excluded, row.stats.mean
            );
            assert!(
                row.stats.n >= 3,
                "Exp. {label} {}: only {} points",
                row.name,
                row.stats.n
            );
            let mean = row.stats.mean.unwrap();
            // The Sironar-N at its paper aperture f/5.6 has real spherical aberration: its best
            // focus lies ~0.25 mm in front of the paraxial image (checked independently below), which
            // biases every measured S by ≈ −0.03 px and ERR_õ by ≈ 0.013. The 0.01 holds for
            // the Batis (and for the Sironar stopped down); the Sironar gets 0.015.
            let bound = if label == "III" && row.name == "sironar" {
                0.015
            } else {
                0.01
            };
            if mean >= bound {
                failures.push(format!(
                    "Exp. {label} {}: mean |ERR_meas − ERR_model| = {mean}",
                    row.name
                ));
            }
        }
    }
    // The Sironar's shift bias is the spherical-aberration focus shift: negative (the real image of
    // o_f lies in front of the MLA, as for a farther object) and of the size the exact trace gives.
    let sironar = r.measurements.iter().find(|m| m.name == "sironar").unwrap();
    let signed: f64 = sironar
        .measured_shifts
        .iter()
        .map(|p| p.s_px - refocus::shift_px(&sironar.params, p.o_mm).unwrap())
        .sum::<f64>()
        / sironar.measured_shifts.len() as f64;
    let delta = sironar_best_focus_offset_mm();
    println!("sironar: mean signed S_meas − S(o) = {signed:+.4} px; exact-trace best focus {delta:+.4} mm from the paraxial image");
    if !(delta < -0.1 && (-0.06..-0.01).contains(&signed)) {
        failures.push(format!(
            "sironar: signed shift bias {signed} px with best-focus offset {delta} mm"
        ));
    }
    for row in &r.exp5.as_ref().unwrap().rows {
        let (p, o) = (row.pertuz_rmse_mm, row.ours_rmse_mm.unwrap());
        println!(
            "Exp. V {}: RMSE Pertuz {p:?} Eq. 32 {o:.3} fitted {:.3}",
            row.name, row.fitted.rmse_mm
        );
        if !p.is_none_or(|p| o < p) {
            failures.push(format!(
                "{}: Eq. 32 RMSE {o} not below Pertuz {p:?}",
                row.name
            ));
        }
    }
    let report = std::fs::read_to_string(&r.report_md).unwrap();
    assert!(report.contains("Experiment I") && report.contains("Table 2"));
    println!("quick run wall time {:.1} s", r.wall_s);

    // Restart: everything expensive comes from the cache.
    let again = reproduce(&opts, &|_| {}).unwrap();
    assert!(
        again.cached.contains(&"measure:sironar".to_string()),
        "{:?}",
        again.cached
    );
    assert!(
        again.cached.contains(&"exp1:batis".to_string()),
        "{:?}",
        again.cached
    );
    // The cache is JSON: values round-trip to within a few ulp.
    assert_eq!(again.measurements.len(), r.measurements.len());
    for (a, b) in again.measurements.iter().zip(&r.measurements) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.measured_shifts.len(), b.measured_shifts.len());
        for (p, q) in a.measured_shifts.iter().zip(&b.measured_shifts) {
            assert!((p.s_px - q.s_px).abs() < 1e-12 && (p.o_mm - q.o_mm).abs() < 1e-9);
        }
    }
    assert!(
        failures.is_empty(),
        "model checks failed:\n{}",
        failures.join("\n")
    );
}
