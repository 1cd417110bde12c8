//! The FPC section of `reproduce` (`plenosim::experiments::fpc`) at quick scale with two chart
//! distances per design: `fpc depth` against real-ray truth, and the distance error of the
//! pupil-ignoring model against a closed form written here from X, d, B and f_M alone
//! (1/v_pp − 1/v = s (k_pp / k − 1)(1 + s / v), Gaussian lens equation), the second run from the
//! cache.
mod common;

use plenosim::experiments::fpc::{run, FpcConfig, FpcModelGeometry, FpcSetupResult};

/// Closed form, independent of the harness's t-based code path: relative distance error of a
/// model that puts the exit pupil in H_cam, for an object at `o`.
fn closed_form_error(g: &FpcModelGeometry, o: f64) -> f64 {
    let (s, f, d, b, x) = (g.sign, g.f_main_mm, g.d_mm, g.b_mm, g.x_mm);
    let i = f * o / (o - f);
    let v = s * (d - i) / b;
    let ratio = (1.0 + b / d) / (1.0 + b / (d - x));
    // s/v_pp = s/v + (ratio − 1)(1 + s/v)  ⇒  1/v_pp = 1/v + s (ratio − 1)(1 + s/v)
    let inv_pp = 1.0 / v + s * (ratio - 1.0) * (1.0 + s / v);
    let v_pp = 1.0 / inv_pp;
    let i_pp = d - s * v_pp * b;
    f * i_pp / (i_pp - f) / o - 1.0
}

fn by_name<'a>(r: &'a [FpcSetupResult], name: &str) -> &'a FpcSetupResult {
    r.iter()
        .find(|s| s.name == name)
        .unwrap_or_else(|| panic!("{name} missing"))
}

#[test]
fn fpc_section_measures_the_exit_pupil_effect() {
    let out = tempfile::tempdir().unwrap();
    let cfg = FpcConfig {
        n_distances: 2,
        ..FpcConfig::quick()
    };
    let mut cached = Vec::new();
    let r = run(
        &cfg,
        &common::lens_dir(),
        &out.path().join("cache"),
        &out.path().join("fpc"),
        &|l| eprintln!("{l}"),
        &mut cached,
    )
    .expect("fpc section");
    assert!(r.failed.is_empty(), "{:?}", r.failed);
    assert_eq!(r.setups.len(), 4);
    assert!(cached.is_empty());
    for s in &r.setups {
        for p in &s.points {
            let v = p.v_measured.expect("a measured virtual depth");
            eprintln!(
                "{} o {:.1}: v {v:.4} exact {:.4} model {:.4}; Δo/o exit pupil {:+.3} %, pupil ignored {:+.3} % (closed form {:+.3} %)",
                s.name,
                p.o_mm,
                p.v_exact,
                p.v_model,
                100.0 * p.exit_pupil_error().unwrap(),
                100.0 * p.principal_plane_error().unwrap(),
                100.0 * p.predicted_principal_plane_error.unwrap()
            );
            // The target: within 3 % of the real-ray virtual depth.
            assert!(
                (v / p.v_exact - 1.0).abs() < 0.03,
                "{}: {v} vs {}",
                s.name,
                p.v_exact
            );
            // The harness's closed form is the one written here.
            let cf = closed_form_error(&s.geometry, p.o_mm);
            assert!(
                (p.predicted_principal_plane_error.unwrap() - cf).abs() < 1e-9,
                "{} {cf}",
                s.name
            );
        }
    }
    // Batis (X ≈ 44 mm): ignoring the exit pupil puts objects several percent too far, for both
    // kinds, as the closed form predicts; the exit-pupil model's own error is much smaller.
    for name in ["batis-keplerian", "batis-galilean"] {
        let s = by_name(&r.setups, name);
        assert!(s.geometry.x_mm > 40.0);
        for p in &s.points {
            let cf = closed_form_error(&s.geometry, p.o_mm);
            let pp = p.principal_plane_error().unwrap();
            let xp = p.exit_pupil_error().unwrap();
            assert!(cf > 0.02, "{name}: closed form {cf}");
            assert!(pp > 0.0, "{name}: {pp}");
            assert!(
                (pp - cf).abs() < 0.35 * cf,
                "{name} at {}: {pp} vs {cf}",
                p.o_mm
            );
            assert!(
                xp.abs() < 0.35 * pp,
                "{name}: exit-pupil {xp} vs ignored {pp}"
            );
        }
    }
    // Sironar (X ≈ 0.2 mm): the two models agree within 0.1 % of the distance.
    for name in ["sironar-keplerian", "sironar-galilean"] {
        let s = by_name(&r.setups, name);
        assert!(s.geometry.x_mm.abs() < 1.0);
        for p in &s.points {
            let d = p.principal_plane_error().unwrap() - p.exit_pupil_error().unwrap();
            assert!(d.abs() < 1e-3, "{name}: {d}");
        }
    }
    for f in ["fpc.csv", "fpc_virtual_depth.png", "fpc_distance_error.png"] {
        assert!(out.path().join("fpc").join(f).is_file(), "{f}");
    }
    let csv = std::fs::read_to_string(out.path().join("fpc/fpc.csv")).unwrap();
    assert!(csv.starts_with("setup,X (mm),o (mm),v measured"), "{csv}");
    assert_eq!(csv.lines().count(), 1 + 4 * 2);

    // Again: every setup from the cache, the same numbers.
    let mut again_cached = Vec::new();
    let again = run(
        &cfg,
        &common::lens_dir(),
        &out.path().join("cache"),
        &out.path().join("fpc"),
        &|_| {},
        &mut again_cached,
    )
    .unwrap();
    assert_eq!(again_cached.len(), 4, "{again_cached:?}");
    for (a, b) in again.setups.iter().zip(&r.setups) {
        assert_eq!(a.name, b.name);
        for (p, q) in a.points.iter().zip(&b.points) {
            assert!((p.v_measured.unwrap() - q.v_measured.unwrap()).abs() < 1e-12);
        }
    }
}
