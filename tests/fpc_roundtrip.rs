//! Design round trip: a Keplerian Batis FPC designed with `camera design --kind fpc-keplerian`,
//! rendered and measured, reproduces its own design table.
//! - B from the white image: the micro-images' centroids (found here by thresholding and
//!   flood fill, not by the calibration under test) are k · d_ML apart, k = 1 + B / a_xp.
//! - The f-number match from the white image: the micro-images' diameter (area above half their
//!   peak) is 2 r_xp · B / a_xp, the MIC pitch for a matched design.
//! - The virtual-depth range: `fpc depth` of charts at the range's ends against the table's
//!   v at near / far.
mod common;

use std::path::PathBuf;

use common::commands::{fpc_depth, render, scene_target, FpcDesign};
use plenosim::lightfield::PlanarImage;

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("plenosim-fpc-roundtrip-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().expect("a number")
}

/// A bright blob: intensity-weighted centroid (px) and pixel count above the threshold.
struct Blob {
    centre: [f64; 2],
    area: usize,
    touches_border: bool,
}

/// 4-connected components of pixels above `threshold`.
fn blobs(img: &PlanarImage, threshold: f32) -> Vec<Blob> {
    let (w, h) = (img.width, img.height);
    let mut seen = vec![false; w * h];
    let mut out = Vec::new();
    for start in 0..w * h {
        if seen[start] || img.data[start] <= threshold {
            continue;
        }
        let mut stack = vec![start];
        seen[start] = true;
        let (mut sw, mut sx, mut sy, mut n, mut border) = (0.0, 0.0, 0.0, 0, false);
        while let Some(p) = stack.pop() {
            let (x, y) = (p % w, p / w);
            let v = f64::from(img.data[p]);
            sw += v;
            sx += v * x as f64;
            sy += v * y as f64;
            n += 1;
            border |= x == 0 || y == 0 || x + 1 == w || y + 1 == h;
            let mut visit = |q: usize| {
                if !seen[q] && img.data[q] > threshold {
                    seen[q] = true;
                    stack.push(q);
                }
            };
            if x > 0 {
                visit(p - 1);
            }
            if x + 1 < w {
                visit(p + 1);
            }
            if y > 0 {
                visit(p - w);
            }
            if y + 1 < h {
                visit(p + w);
            }
        }
        out.push(Blob {
            centre: [sx / sw, sy / sw],
            area: n,
            touches_border: border,
        });
    }
    out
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
    let peak = img.data.iter().copied().fold(0.0f32, f32::max);
    let all = blobs(&img, 0.5 * peak);
    let inner: Vec<&Blob> = all.iter().filter(|b| !b.touches_border).collect();
    assert!(inner.len() > 100, "{} micro-images", inner.len());
    let mut areas: Vec<usize> = inner.iter().map(|b| b.area).collect();
    areas.sort_unstable();
    let median_area = areas[areas.len() / 2] as f64;
    // Separate micro-images, not merged ones.
    assert!(
        areas[areas.len() - 1] as f64 <= 1.3 * median_area,
        "{areas:?}"
    );
    let p_design = f64::from(j["pixels_per_microlens"].as_u64().unwrap() as u32);
    // MIC spacing: every neighbour pair.
    let mut gaps = Vec::new();
    for (q, a) in inner.iter().enumerate() {
        for c in &inner[q + 1..] {
            let l = (a.centre[0] - c.centre[0]).hypot(a.centre[1] - c.centre[1]);
            if (l / p_design - 1.0).abs() < 0.2 {
                gaps.push(l);
            }
        }
    }
    let pitch_px = gaps.iter().sum::<f64>() / gaps.len() as f64;
    let k = pitch_px * s_px / d_ml;
    let b_from_pitch = (k - 1.0) * a_xp;
    // Diameter: area above half the peak, as a disc.
    let diameter_px = 2.0 * (median_area / std::f64::consts::PI).sqrt();
    let b_from_diameter = diameter_px * s_px * a_xp / (2.0 * r_xp);
    eprintln!(
        "pitch {pitch_px:.4} px ({} pairs), B from pitch {b_from_pitch:.5} mm, diameter {diameter_px:.3} px, B from diameter {b_from_diameter:.5} mm, design B {b:.5} mm",
        gaps.len()
    );
    assert!(
        (b_from_pitch / b - 1.0).abs() < 0.01,
        "B from the MIC pitch {b_from_pitch} vs design {b}"
    );
    assert!(
        (b_from_diameter / b - 1.0).abs() < 0.03,
        "B from the micro-image diameter {b_from_diameter} vs design {b}"
    );

    // Virtual-depth range at the range's ends.
    let v_table = [f(&j["v_near_far"][0]), f(&j["v_near_far"][1])];
    for (q, o) in [400.0, 1000.0].into_iter().enumerate() {
        let scene = tmp(&format!("chart-{o}.toml"));
        scene_target(&cam, o, "resolution-chart", &scene);
        let raw = tmp(&format!("raw-{o}.exr"));
        render(&cam, Some(&scene), 16, &raw);
        let est = fpc_depth(&raw, &white, &cam, None);
        let v = f(&est["virtual_depth_median"]);
        eprintln!("o {o} mm: fpc depth {v:.4}, design table {:.4}", v_table[q]);
        assert!(
            (v / v_table[q] - 1.0).abs() < 0.03,
            "o {o}: {v} vs table {}",
            v_table[q]
        );
    }
}
