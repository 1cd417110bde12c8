//! Thin against thick microlenses: the renderer's ray generation and the exact-ray truth must
//! model the same plano-convex microlens (aperture on the curved front, principal planes at the
//! front vertex and t·(1 − 1/n) behind it), so that S_thin − S_thick agrees between the two.
mod common;

use glam::{DVec2, DVec3};
use plenosim::camera::mla::MicrolensModel;
use plenosim::camera::raygen::{mic_position_mm, RayGenerator};
use plenosim::camera::truth::{exact_shift_px, TruthOptions};
use plenosim::camera::{Camera, Sensor};
use plenosim::experiments::measure::{target_distances_mm, MeasureConfig};
use plenosim::experiments::setups::{build_setup, find_setup, BuiltSetup};
use plenosim::model::{refocus, SpcParams};
use plenosim::optics::trace::{trace, Direction, Ray, TraceOutcome};
use plenosim::render::tolerance::with_microlens_model;

fn sironar() -> BuiltSetup {
    common::paper_setup("sironar", "paper", 129)
}

/// Lens-frame point at the centre of the pixel nearest `mic` + (k, 0) px, mm.
fn pixel_centre(camera: &Camera, mic: DVec2, k: i32) -> DVec2 {
    let sp = camera.sensor.s_px_mm;
    DVec2::new(
        ((mic.x / sp - 0.5).round() + 0.5 + f64::from(k)) * sp,
        ((mic.y / sp - 0.5).round() + 0.5) * sp,
    )
}

/// The renderer's rays of the pixel centred at `centre`: pixel area and microlens aperture
/// sampled on an n × n × n × n midpoint grid; each ray leaves the microlens toward the main lens.
fn pixel_rays(camera: &Camera, centre: DVec2, n: u32) -> Vec<(f64, Ray)> {
    let gen = RayGenerator::new(camera);
    let sp = camera.sensor.s_px_mm;
    let mid = |q: u32| (f64::from(q) + 0.5) / f64::from(n);
    let mut rays = Vec::new();
    for a in 0..n * n {
        let p = centre + (DVec2::new(mid(a % n), mid(a / n)) - DVec2::splat(0.5)) * sp;
        for b in 0..n * n {
            if let Ok(r) = gen.to_main_lens(p, DVec2::new(mid(b % n), mid(b / n))) {
                rays.push((r.weight, r.ray));
            }
        }
    }
    rays
}

/// The flux-weighted mean object-plane x (mm) of the renderer's rays of the pixel centred at
/// `centre`, traced backwards through the main lens to the plane at `o_mm` from H_scene.
fn object_centroid(camera: &Camera, centre: DVec2, o_mm: f64, n: u32) -> f64 {
    let z_obj = camera.first_order.h_scene_z_mm - o_mm;
    let (mut sw, mut sx) = (0.0, 0.0);
    for (w, ray) in pixel_rays(camera, centre, n) {
        let TraceOutcome::Passed(out) = trace(&camera.state, ray, Direction::Reverse) else {
            continue;
        };
        let Some(t) = out.t_at_z(z_obj) else {
            continue;
        };
        sw += w;
        sx += w * out.at(t).x;
    }
    sx / sw
}

/// The renderer's own geometric S (paper sign, px) at `o_mm`, no image processing: the pixel at
/// view offset t (px from its MIC, along x) under microlens i sees the object around
/// x(i, t) ≈ A + B·i + C·t, so a point at x appears in view t at i = (x − A − C·t)/B, a light-field
/// slope ∂i/∂t = −C/B, and S = C/B in the paper's sign (a pixel at +x sees the −x side of the
/// pupil). A, B, C by least squares over five microlenses across the centre and their pixels
/// with |t| ≤ 2.5.
fn renderer_shift_px(camera: &Camera, o_mm: f64, n: u32) -> f64 {
    let m = camera.mla.unwrap().mla;
    let (ic, jc) = (m.count_x / 2, m.count_y / 2);
    let sp = camera.sensor.s_px_mm;
    let mut rows: Vec<([f64; 3], f64)> = Vec::new();
    for i in ic - 2..=ic + 2 {
        let mic = mic_position_mm(camera, i, jc).unwrap();
        for k in -3..=3 {
            let c = pixel_centre(camera, mic, k);
            let t = (c.x - mic.x) / sp;
            if t.abs() <= 2.5 {
                rows.push(([1.0, f64::from(i), t], object_centroid(camera, c, o_mm, n)));
            }
        }
    }
    // Normal equations of the 3-parameter fit.
    let mut a = [[0.0; 3]; 3];
    let mut y = [0.0; 3];
    for (r, v) in &rows {
        for p in 0..3 {
            y[p] += r[p] * v;
            for q in 0..3 {
                a[p][q] += r[p] * r[q];
            }
        }
    }
    let m3 = glam::DMat3::from_cols_array_2d(&a).transpose();
    let sol = m3.inverse() * DVec3::from_array(y);
    sol.z / sol.y
}

/// The thick microlens's aperture is its curved front: the renderer, which samples the flat back
/// face backwards from a pixel, must sample exactly the rays that leave through the front cell of
/// its microlens, whatever the pixel's offset from the MIC. Independent check: the front exit
/// points of the generated rays, against the cell (geometry), and the closed form of what the
/// old back-face cell did (each view's window moved by −κ·k·s_px at the front,
/// κ = t/(n·b), b the back-face–sensor gap).
#[test]
fn thick_microlens_samples_its_front_cell() {
    let b = sironar();
    let cam = &b.camera;
    let placed = cam.mla.unwrap();
    let m = placed.mla;
    let half = 0.5 * m.diameter_mm;
    let kappa = m.thickness_mm / (m.n * (cam.sensor_z_mm - placed.back_z_mm));
    let gen = RayGenerator::new(cam);
    // The centre, the middle of an edge and a corner of the lattice.
    for (i, j) in [(64, 64), (0, 64), (1, 127)] {
        let (cx, cy) = m.centre_mm(i, j);
        let mic = mic_position_mm(cam, i, j).unwrap();
        let mut ks = Vec::new();
        for k in -4..=4 {
            let p = pixel_centre(cam, mic, k);
            let n = 48u32;
            let (mut sw, mut sx) = (0.0, 0.0);
            let (mut lo, mut hi) = (DVec2::splat(f64::MAX), DVec2::splat(f64::MIN));
            for q in 0..n * n {
                let uv = DVec2::new(
                    (f64::from(q % n) + 0.5) / f64::from(n),
                    (f64::from(q / n) + 0.5) / f64::from(n),
                );
                let Ok(r) = gen.to_main_lens(p, uv) else {
                    continue;
                };
                // The ray starts where it leaves the curved front.
                let h = DVec2::new(r.ray.origin.x - cx, r.ray.origin.y - cy);
                assert!(
                    h.x.abs() <= half * (1.0 + 1e-12) && h.y.abs() <= half * (1.0 + 1e-12),
                    "lens ({i},{j}) view {k}: the ray leaves the front at {h:?} mm from the \
                     centre, outside the cell (half side {half} mm)"
                );
                lo = lo.min(h);
                hi = hi.max(h);
                // The grid maps (near-affinely) onto the front cell: count each exit point once.
                sw += 1.0;
                sx += h.x;
            }
            // The sampled window covers the whole cell (within the grid spacing).
            let gap = 2.0 * m.diameter_mm / f64::from(n);
            assert!(
                lo.x < -half + gap && lo.y < -half + gap && hi.x > half - gap && hi.y > half - gap,
                "lens ({i},{j}) view {k}: front exits span {lo:?} … {hi:?}, cell ±{half}"
            );
            // The outermost ring of the window lies beyond the cell: the window holds the preimage.
            for uv in [[1e-4, 0.5], [0.9999, 0.5], [0.5, 1e-4], [0.5, 0.9999]] {
                assert!(
                    gen.to_main_lens(p, DVec2::from_array(uv)).is_err(),
                    "lens ({i},{j}) view {k}: window edge {uv:?} still inside the cell"
                );
            }
            ks.push((f64::from(k), sx / sw));
        }
        // Slope of the view's mean front exit point against k, mm per view.
        let n = ks.len() as f64;
        let (mk, mx) = (
            ks.iter().map(|p| p.0).sum::<f64>() / n,
            ks.iter().map(|p| p.1).sum::<f64>() / n,
        );
        let slope = ks.iter().map(|p| (p.0 - mk) * (p.1 - mx)).sum::<f64>()
            / ks.iter().map(|p| (p.0 - mk).powi(2)).sum::<f64>();
        let old = -kappa * cam.sensor.s_px_mm;
        eprintln!(
            "lens ({i},{j}): mean front exit point moves {slope:+.3e} mm per view (the back-face cell: \
             {old:+.3e} mm, i.e. S moved by {:+.5} px)",
            old / m.d_ml_mm
        );
        assert!(
            slope.abs() < 0.1 * old.abs(),
            "lens ({i},{j}): each view's window moves {slope:.3e} mm per view at the front \
             (the back-face cell moved it {old:.3e})"
        );
    }
}

/// S_thin − S_thick of the renderer's own rays (no image processing) against the exact-ray truth,
/// which traces the same two microlens models forwards, and against Eq. 6 with the principal
/// plane moved by t(1 − 1/n). Before the renderer sampled the thick lens's front cell, the
/// renderer's change was +0.004 … +0.006 px and the truth's −0.002 … −0.003 px.
#[test]
fn thin_minus_thick_agrees_between_renderer_and_truth() {
    let b = sironar();
    let thick = b.camera.clone();
    let thin = with_microlens_model(&thick, MicrolensModel::Thin);
    let m = thick.mla.unwrap().mla;
    let mcfg = MeasureConfig {
        n_distances: 5,
        max_abs_shift_px: 0.8,
        ..MeasureConfig::quick()
    };
    let ds = target_distances_mm(&b.params, &mcfg).unwrap();
    let opts = TruthOptions {
        rays_across: 60,
        views: Some(5),
    };
    let p_thin = SpcParams {
        d_mm: b.params.d_mm + m.thickness_mm * (1.0 - 1.0 / m.n),
        ..b.params
    };
    for &o in [ds[0], ds[2], ds[4]].iter() {
        let eq6 = refocus::shift_px(&b.params, o).unwrap();
        let eq6_change = refocus::shift_px(&p_thin, o).unwrap() - eq6;
        let r_thick = renderer_shift_px(&thick, o, 8);
        let r_thin = renderer_shift_px(&thin, o, 8);
        let e_thick = exact_shift_px(&thick, Some(o), &opts).unwrap();
        let e_thin = exact_shift_px(&thin, Some(o), &opts).unwrap();
        let (dr, de) = (r_thin - r_thick, e_thin - e_thick);
        eprintln!(
            "o {o:.2} mm: Eq. 6 {eq6:+.5}, thin − thick {eq6_change:+.5}; renderer thick \
             {r_thick:+.5} thin {r_thin:+.5} (thin − thick {dr:+.5}); truth thick {e_thick:+.5} \
             thin {e_thin:+.5} (thin − thick {de:+.5}) px"
        );
        assert!(
            (dr - de).abs() < 0.0015,
            "o = {o}: renderer thin − thick {dr:+.5} px, truth {de:+.5} px"
        );
        assert!(
            dr < 0.0 && (dr - eq6_change).abs() < 0.002,
            "o = {o}: renderer thin − thick {dr:+.5} px, Eq. 6 {eq6_change:+.5} px"
        );
        assert!(
            (r_thick - e_thick).abs() < 0.01,
            "o = {o}: renderer's geometric S {r_thick:+.5} px, truth {e_thick:+.5} px"
        );
    }
}

/// The tradeoff study's MLA knob by its own machinery (white image and star renders of the
/// Sironar SPC at the study's five distances, 16 spp, decoded, phase-shift + Laplacian search),
/// printed beside the exact-ray truth: the measured S_thin − S_thick and the image-processing
/// term S_measured − S_exact of each model. Minutes on two cores, so not run by default:
/// `cargo test --test camera_truth_thick -- --ignored --nocapture`.
#[test]
#[ignore]
fn measured_thin_minus_thick() {
    use plenosim::experiments::measure::{
        render_mono, render_mono_with, shift_search_options, star_world, PAPER_FROM_LIGHTFIELD,
    };
    use plenosim::lightfield::{search_shift, DecodeOptions, Decoder, FocusMeasure, RefocusMethod};
    use plenosim::optics::batch::Precision;
    use plenosim::render::UniformEmitter;
    let b = sironar();
    let thin_b = BuiltSetup {
        camera: with_microlens_model(&b.camera, MicrolensModel::Thin),
        ..b.clone()
    };
    let mcfg = MeasureConfig {
        n_distances: 5,
        max_abs_shift_px: 0.8,
        ..MeasureConfig::quick()
    };
    let ds = target_distances_mm(&b.params, &mcfg).unwrap();
    let search = shift_search_options(
        &b.params,
        &ds,
        RefocusMethod::PhaseShift,
        FocusMeasure::Laplacian,
    )
    .unwrap();
    let opts = TruthOptions {
        rays_across: 60,
        views: Some(5),
    };
    let measure = |setup: &BuiltSetup| -> Vec<f64> {
        let white = render_mono(setup, &UniformEmitter([1.0; 3]), 32, 1).unwrap();
        let dec = Decoder::from_white(
            &white,
            &DecodeOptions {
                pitch_hint_px: Some(f64::from(setup.design.pixels_per_microlens)),
                views: Some(5),
                ..DecodeOptions::default()
            },
        )
        .unwrap();
        ds.iter()
            .enumerate()
            .map(|(q, &o)| {
                let world = star_world(setup, o).unwrap();
                let raw = render_mono_with(&setup.camera, &world, 16, 2 + q as u64, Precision::F64)
                    .unwrap();
                let lf = dec.decode(&raw).unwrap().luminance();
                PAPER_FROM_LIGHTFIELD * search_shift(&lf, &search).unwrap().shift_px
            })
            .collect()
    };
    let (m_thick, m_thin) = (measure(&b), measure(&thin_b));
    let (mut sum_m, mut sum_e) = (0.0, 0.0);
    for (q, &o) in ds.iter().enumerate() {
        let e_thick = exact_shift_px(&b.camera, Some(o), &opts).unwrap();
        let e_thin = exact_shift_px(&thin_b.camera, Some(o), &opts).unwrap();
        let (dm, de) = (m_thin[q] - m_thick[q], e_thin - e_thick);
        sum_m += dm;
        sum_e += de;
        eprintln!(
            "o {o:.2} mm: measured thick {:+.5} thin {:+.5} (thin − thick {dm:+.5}); exact thick \
             {e_thick:+.5} thin {e_thin:+.5} (thin − thick {de:+.5}); image terms thick {:+.5} \
             thin {:+.5} px",
            m_thick[q],
            m_thin[q],
            m_thick[q] - e_thick,
            m_thin[q] - e_thin
        );
    }
    let n = ds.len() as f64;
    eprintln!(
        "mean thin − thick: measured {:+.5}, exact {:+.5}, image-term difference {:+.5} px",
        sum_m / n,
        sum_e / n,
        (sum_m - sum_e) / n
    );
    assert!(
        sum_m / n < 0.0,
        "measured thin − thick {:+.5} px",
        sum_m / n
    );
}

/// What sampling the thick microlens's cell on its back face (the renderer before the fix) did
/// to every setup of `reproduce`: each view's window moved by −κ·k·s_px at the front, so S moved
/// by −κ·s_px/d_ML, κ = t/(n·b), b the back-face–sensor gap. Printed for the report.
#[test]
#[ignore]
fn old_back_face_bias_per_setup() {
    for name in [
        "sironar",
        "sironar-inf",
        "batis",
        "batis-inf",
        "pentax",
        "pentax-inf",
        "olympus",
        "olympus-inf",
        "canon-rf",
        "canon-rf-inf",
        "sony",
        "sony-inf",
    ] {
        let b = build_setup(
            find_setup(name).unwrap(),
            &common::root().join("lenses"),
            Sensor::preset("paper").unwrap(),
            129,
        )
        .unwrap();
        let placed = b.camera.mla.unwrap();
        let m = placed.mla;
        let gap = b.camera.sensor_z_mm - placed.back_z_mm;
        let kappa = m.thickness_mm / (m.n * gap);
        eprintln!(
            "{name}: f_m {:.4} mm, b {gap:.4} mm, kappa {kappa:.5}, S moved by {:+.5} px",
            m.f_m_mm,
            -kappa * b.camera.sensor.s_px_mm / m.d_ml_mm
        );
    }
}
