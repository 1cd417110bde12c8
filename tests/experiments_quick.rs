//! `reproduce --quick` end to end: renders, decodes and measures the two quick setups, and checks
//! the measured values against the paper's models (independent of the measurement: Eq. 6, Eqs. 13
//! and 15, Eq. 32 vs Pertuz et al.). Also checks that a restart loads the cached measurements.
use glam::DVec3;
use plenosim::camera::config::prepare_lens;
use plenosim::camera::mla::MicrolensModel;
use plenosim::camera::FocusSetting;
use plenosim::experiments::reproduce::{reproduce, ReproduceOptions, Scale};
use plenosim::experiments::tradeoff::{Knob, MainLensModel, Precision, Setting};
use plenosim::lightfield::{FocusMeasure, RefocusMethod};
use plenosim::model::refocus;
use plenosim::optics::file::load_lens_any;
use plenosim::optics::focus::{object_z, FocusTarget};
use plenosim::optics::trace::trace;
use plenosim::optics::{Direction, Ray};

mod common;

/// Best-RMS-focus offset (mm, + toward the sensor) of the Sironar-N at f/5.6 focused at 500 mm from
/// its paraxial image plane: an exact on-axis fan over the pupil, area-weighted, scanned along z.
fn sironar_best_focus_offset_mm() -> f64 {
    let lens = load_lens_any(&common::lens_path(common::SIRONAR)).unwrap();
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
    let out = tempfile::tempdir().unwrap();
    let opts = ReproduceOptions::new(Scale::Quick, out.path().to_path_buf(), common::lens_dir());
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
            // the Batis (and for the Sironar stopped down); the Sironar gets 0.015, in Exp. IV too:
            // its optics alone (S_exact against Eq. 15) give ≈ 0.009 there, and with the
            // focus-measure pre-filter (issue 23) the measured shifts no longer carry the aliasing
            // bias that partly cancelled it, so 0.0115 is measured.
            let bound = if row.name == "sironar" { 0.015 } else { 0.01 };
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
    let t = r
        .tradeoff
        .as_ref()
        .expect("the tradeoff study runs on the Sironar");
    for row in &t.rows {
        println!(
            "tradeoff {:<24} {:<34} {:>10.4} s  err {:.4} (max {:.4}) vs Eq.6 {:.4}  edge {}",
            row.knob,
            row.variant,
            row.time_s,
            row.error_px,
            row.max_error_px,
            row.error_vs_eq6_px,
            row.at_range_edge
        );
    }
    println!(
        "tradeoff thin change measured {:+.4} predicted {:+.4}; trace {:?}; wall {:.1} s",
        t.thin_measured_shift_change_px, t.thin_predicted_shift_change_px, t.trace, t.wall_s
    );
    // Speed against accuracy: values only (speed is never asserted).
    let knob = |k: Knob| t.rows_of(k).collect::<Vec<_>>();
    let variant = |v: Setting| t.row(v).unwrap_or_else(|| panic!("no {v:?}"));
    let spp = knob(Knob::Spp);
    assert!(spp.len() >= 3 && spp.last().unwrap().error_px == 0.0);
    // Against the largest spp, the error of the fewest samples is at least twice that of the
    // second-largest spp (the reference is left out: its error is 0 by definition).
    let (e_few, e_more) = (spp[0].error_px, spp[spp.len() - 2].error_px);
    if !(e_more > 0.0 && e_few > 2.0 * e_more) {
        failures.push(format!(
            "spp: error {e_few} px at {} spp vs {e_more} px at {} spp",
            spp[0].variant,
            spp[spp.len() - 2].variant
        ));
    }
    // The sampling noise at the base spp bounds what the other base-spp variants may be blamed for.
    let noise = variant(Setting::Spp(t.config.base_spp)).error_px;
    // Thin vs thick MLA: a real, finite difference, bounded by the Eq. 6 effect of moving the
    // array's principal plane by t(1 − 1/n) plus the sampling noise (3× each).
    let thin = variant(Setting::Mla(MicrolensModel::Thin)).error_px;
    let thin_bound = 3.0 * t.thin_predicted_shift_change_px.abs() + 3.0 * noise;
    if !(thin.is_finite() && thin > 0.0 && thin < thin_bound) {
        failures.push(format!("thin MLA: |ΔS| {thin} px, bound {thin_bound} px"));
    }
    // f32 vs f64 main-lens trace (same samples): the rounding moves S by less than the sampling
    // noise at the same spp, and below 0.01 px.
    let f32e = variant(Setting::TracePrecision(Precision::F32)).error_px;
    if !(f32e < noise && f32e < 0.01) {
        failures.push(format!(
            "f32 trace: |ΔS| {f32e} px, sampling noise {noise} px"
        ));
    }
    // Bilinear refocusing is biased (whole-pixel shifts of the outer views), far beyond the spread
    // of the focus measures under phase-shift refocusing.
    let bil = variant(Setting::Refocus {
        method: RefocusMethod::Bilinear,
        measure: FocusMeasure::Laplacian,
    })
    .error_px;
    let phase_spread = knob(Knob::RefocusFocusMeasure)
        .iter()
        .filter(|x| {
            matches!(
                x.setting,
                Setting::Refocus {
                    method: RefocusMethod::PhaseShift,
                    ..
                }
            )
        })
        .map(|x| x.error_px)
        .fold(0.0, f64::max);
    if !(bil > 3.0 * phase_spread && bil > 0.02) {
        failures.push(format!(
            "bilinear refocus error {bil} px vs phase-shift spread {phase_spread} px"
        ));
    }
    // Eq. 6 vs the exact trace: the study's own distances and spp give the same aberration bias as
    // Experiment II's measurement (independent renders) to 0.01 px.
    let parax = variant(Setting::MainLens(MainLensModel::Paraxial)).error_px;
    let e2_sironar = e2
        .rows
        .iter()
        .find(|x| x.name == "sironar")
        .unwrap()
        .shift
        .mean
        .unwrap();
    if (parax - e2_sironar).abs() > 0.01 {
        failures.push(format!(
            "paraxial error {parax} px vs Exp. II {e2_sironar} px"
        ));
    }
    let csv = std::fs::read_to_string(out.path().join("tradeoff/tradeoff.csv")).unwrap();
    assert!(
        csv.starts_with("knob,variant,time_s,error_px,reference"),
        "{csv}"
    );
    assert!(out.path().join("tradeoff/tradeoff.png").exists());

    let report = std::fs::read_to_string(&r.report_md).unwrap();
    assert!(report.contains("Experiment I") && report.contains("Table 2"));
    assert!(
        report.contains("## Speed against accuracy") && report.contains("tradeoff/tradeoff.png")
    );
    let d = r
        .diffraction
        .as_ref()
        .expect("the diffraction section runs on the Sironar");
    assert_eq!(d.mtf.len(), 3);
    assert!(
        report.contains("## Diffraction: what it changes")
            && report.contains("diffraction/mtf.png")
    );
    println!("quick run wall time {:.1} s", r.wall_s);

    // Restart: everything expensive comes from the cache.
    let again = reproduce(&opts, &|_| {}).unwrap();
    assert!(
        again.cached.contains(&"measure:sironar".to_string()),
        "{:?}",
        again.cached
    );
    assert!(
        again.cached.contains(&"tradeoff:sironar".to_string()),
        "{:?}",
        again.cached
    );
    assert!(
        again.cached.contains(&"diffraction:sironar".to_string()),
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
