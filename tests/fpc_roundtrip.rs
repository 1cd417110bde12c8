//! Design round trip: a Keplerian Batis FPC designed with `camera design --kind fpc-keplerian`,
//! rendered and measured, reproduces its own design table.
//! - B from the white image: its period (autocorrelation, not the calibration under test) is the
//!   MIC spacing k · d_ML, k = 1 + B / a_xp.
//! - The f-number match from the white image: the micro-images' diameter (from the share of the
//!   sensor above half the plateau) is 2 r_xp · B / a_xp, the MIC pitch for a matched design.
//! - The virtual-depth range: `fpc depth` of charts at the range's ends against the table's
//!   v at near / far (the design places the MLA from the real-ray foci) and `camera truth`'s
//!   real-ray virtual depth.
//!
//! The microlens focal length f_m does not show in a one-type white image beyond the rim blur of
//! the pupil image (used to tell types apart, `tests/fpc_calibrate.rs`), so it is not measured here.
//! B is checked to 3 % (diameter), not 1 %: see the comments at the asserts.
mod common;

use std::path::PathBuf;

use common::commands::{camera_truth, fpc_depth, render, scene_target, FpcDesign};
use plenosim::lightfield::PlanarImage;

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("plenosim-fpc-roundtrip-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().expect("a number")
}

/// Autocorrelation of the mean-free image at horizontal lag `lag` px (rows 20 % … 80 % of the
/// height, so the hexagonal rows' half-pitch shift averages out over whole rows).
fn autocorrelation(img: &PlanarImage, mean: f64, lag: usize) -> f64 {
    let (w, h) = (img.width, img.height);
    let mut sum = 0.0;
    for y in h / 5..4 * h / 5 {
        for x in 0..w - lag {
            let a = f64::from(img.data[y * w + x]) - mean;
            let b = f64::from(img.data[y * w + x + lag]) - mean;
            sum += a * b;
        }
    }
    sum / ((w - lag) as f64)
}

#[test]
fn keplerian_design_round_trip() {
    let cam = tmp("kepler.toml");
    let j = FpcDesign::batis("fpc-keplerian").run(&cam);
    let (b, a_xp, d_ml) = (f(&j["b_mm"]), f(&j["a_xp_mm"]), f(&j["d_ml_mm"]));
    let r_xp = f(&j["first_order"]["exit_pupil_radius_mm"]);
    let s_px = f(&j["pixel_um"]) * 1e-3;
    // a_xp from the first-order data: d − X.
    assert!((a_xp - (f(&j["d_mm"]) - f(&j["first_order"]["x_mm"]))).abs() < 1e-9);

    let white = tmp("white.exr");
    render(&cam, None, 16, &white);
    let img = PlanarImage::load(&white).unwrap().luminance();
    let p_design = f64::from(j["pixels_per_microlens"].as_u64().unwrap() as u32);
    // MIC spacing from the white image's periodicity: the autocorrelation peak near 10 pitches
    // (a long baseline: the peak's sub-pixel error is divided by ten), parabola through the best
    // three integer lags.
    let mean = img.data.iter().map(|&v| f64::from(v)).sum::<f64>() / img.data.len() as f64;
    let guess = (10.0 * p_design).round() as usize;
    let lags: Vec<(usize, f64)> = (guess - 4..=guess + 4)
        .map(|l| (l, autocorrelation(&img, mean, l)))
        .collect();
    let q = (1..lags.len() - 1)
        .max_by(|&a, &b| lags[a].1.total_cmp(&lags[b].1))
        .unwrap();
    let (cm, c0, cp) = (lags[q - 1].1, lags[q].1, lags[q + 1].1);
    let peak = lags[q].0 as f64 + 0.5 * (cm - cp) / (cm - 2.0 * c0 + cp);
    let pitch_px = peak / 10.0;
    let k = pitch_px * s_px / d_ml;
    let b_from_pitch = (k - 1.0) * a_xp;
    // Diameter: the share of the sensor above half the plateau, as hexagonally packed discs of
    // diameter D on pitch P cover π/(2√3) (D/P)².
    let mut lit: Vec<f32> = img.data.iter().copied().filter(|&v| v > 0.0).collect();
    lit.sort_by(f32::total_cmp);
    let plateau = lit[lit.len() * 3 / 4];
    let (w, h) = (img.width, img.height);
    let (mut above, mut n) = (0usize, 0usize);
    for y in h / 5..4 * h / 5 {
        for x in w / 5..4 * w / 5 {
            n += 1;
            above += usize::from(img.data[y * w + x] > 0.5 * plateau);
        }
    }
    let fill = above as f64 / n as f64;
    let diameter_px = pitch_px * (fill * 2.0 * 3f64.sqrt() / std::f64::consts::PI).sqrt();
    let b_from_diameter = diameter_px * s_px * a_xp / (2.0 * r_xp);
    // The same with the real cone at the MLA centre (the table's reverse-traced tan u).
    let tan_u = f(&j["tan_u_real_ray"]);
    let b_from_diameter_real = diameter_px * s_px / (2.0 * tan_u);
    eprintln!(
        "tan u real {tan_u:.6} vs paraxial {:.6}; B from diameter with the real cone {b_from_diameter_real:.5} mm ({:+.2} %)",
        r_xp / a_xp,
        100.0 * (b_from_diameter_real / b - 1.0)
    );
    eprintln!(
        "pitch {pitch_px:.4} px (design {:.4}), B from pitch {b_from_pitch:.5} mm, fill {fill:.4}, diameter {diameter_px:.3} px, B from diameter {b_from_diameter:.5} mm, design B {b:.5} mm",
        (1.0 + b / a_xp) * d_ml / s_px
    );
    // The table's MIC pitch (p whole pixels) within 1 %.
    assert!(
        (pitch_px / p_design - 1.0).abs() < 0.01,
        "MIC pitch {pitch_px} vs design {p_design}"
    );
    // B from the micro-image diameter (the f-number match) within 3 %.
    assert!(
        (b_from_diameter / b - 1.0).abs() < 0.03,
        "B from the micro-image diameter {b_from_diameter} vs design {b}"
    );
    // B from the pitch is 32 times as sensitive (k − 1 = B / a_xp ≈ 0.03): the measured period
    // is 0.3 % above the paraxial one (measured 25.078 px, 10 pitches), i.e. the white
    // micro-images are centred as if projected from a point ≈ 4.6 mm behind the paraxial exit
    // pupil (the Batis's pupil aberration at f/2.8), and B comes out ≈ 10 % high. Only the
    // direction and size are pinned here.
    assert!(
        b_from_pitch > b && b_from_pitch < 1.15 * b,
        "B from the MIC pitch {b_from_pitch} vs design {b}"
    );

    // Virtual-depth range at the range's ends: the table's v (real-ray foci, the default
    // `image_model`) against `fpc depth` of a chart at near and at far, within 1 %, and against
    // `camera truth`'s real-ray virtual depth of the written camera file.
    assert_eq!(j["image_model"], "real-ray");
    let v_table = [f(&j["v_near_far"][0]), f(&j["v_near_far"][1])];
    let v_paraxial = [
        f(&j["v_near_far_paraxial"][0]),
        f(&j["v_near_far_paraxial"][1]),
    ];
    // The table's near end is the two-view limit v = 2 for real rays; the paraxial image of
    // near lies 0.14 B farther from the MLA (spherical aberration of the Batis at f/2.8).
    assert!((v_table[0] - 2.0).abs() < 1e-6, "v near {}", v_table[0]);
    assert!(
        v_paraxial[0] < 0.96 * v_table[0],
        "paraxial v near {} vs real-ray {}",
        v_paraxial[0],
        v_table[0]
    );
    for (q, o) in [400.0, 1000.0].into_iter().enumerate() {
        let scene = tmp(&format!("chart-{o}.toml"));
        scene_target(&cam, o, "resolution-chart", &scene);
        let raw = tmp(&format!("raw-{o}.exr"));
        render(&cam, Some(&scene), 16, &raw);
        let est = fpc_depth(&raw, &white, &cam, None);
        let v = f(&est["virtual_depth_median"]);
        let exact = f(&camera_truth(&cam, o)["virtual_depth_exact"]);
        eprintln!(
            "o {o} mm: fpc depth {v:.4}, exact {exact:.4}, design table {:.4} (paraxial {:.4})",
            v_table[q], v_paraxial[q]
        );
        assert!(
            (exact / v_table[q] - 1.0).abs() < 1e-3,
            "o {o}: truth {exact} vs table {}",
            v_table[q]
        );
        assert!(
            (v / v_table[q] - 1.0).abs() < 0.01,
            "o {o}: fpc depth {v} vs table {}",
            v_table[q]
        );
    }
}

/// `--paraxial` keeps the old table: the MLA placed from the paraxial images (v near = 2 for the
/// paraxial image), with the real-ray v beside it.
#[test]
fn paraxial_design_keeps_the_old_table() {
    let cam = tmp("kepler-paraxial.toml");
    let mut a = FpcDesign::batis("fpc-keplerian").args(&cam);
    a.push("--paraxial".into());
    a.push("--json".into());
    let refs: Vec<&dyn AsRef<std::ffi::OsStr>> =
        a.iter().map(|s| s as &dyn AsRef<std::ffi::OsStr>).collect();
    let j = common::plenosim_json(&refs);
    assert_eq!(j["image_model"], "paraxial");
    assert!((f(&j["v_near_far"][0]) - 2.0).abs() < 1e-6);
    assert_eq!(j["v_near_far"], j["v_near_far_paraxial"]);
    let exact = f(&camera_truth(&cam, 400.0)["virtual_depth_exact"]);
    let real = f(&j["v_near_far_real_ray"][0]);
    assert!(
        (exact / real - 1.0).abs() < 1e-3,
        "truth {exact} vs table real-ray {real}"
    );
    assert!(real > 2.1, "real-ray v near {real}");
}
