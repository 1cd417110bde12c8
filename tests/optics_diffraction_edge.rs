//! A micro-image's edge in a white image against the diffraction of its microlens aperture
//! (issue 27, item 3's last test).
//!
//! The camera: the Sironar-N designed at f/16 (microlens f-number ≈ 20) on a small sensor of 2 µm
//! pixels, 3 × 3 microlenses of 100 µm, then stopped down to f/32 so that each micro-image is a disc
//! of half the cell's width with dark space around it. The square microlens aperture (side d,
//! sensor at z behind its flat back face) spreads light per axis as sinc²: first zero λ z / d
//! ≈ 5.5 px at 550 nm, well above a pixel.
//!
//! The prediction, independent of the renderer's diffraction code: a backward ray from pixel p
//! through aperture point a, its direction cosines shifted by Δ (in air: Snell at the flat back
//! face carries the shift in the glass out as n Δ_glass = x / (k₀ h)), is the undiffracted ray from
//! p − z Δ through a. So the diffracted white image inside the micro-image's cell is the
//! geometric one (the `off` render, restricted to the cell: the pixel's ray passes its own
//! microlens) convolved with the pixel-integrated Fraunhofer pattern: per axis
//! f(ξ) = sin²(ξ/s) / (π s (ξ/s)²), s = z λ / (2π h), h = d / 2, integrated here by Simpson's
//! rule. Compared: the azimuthally averaged profiles across the micro-image's edge and their
//! 10–90 % widths.
mod common;

use std::sync::atomic::AtomicBool;

use plenosim::camera::raygen::mic_magnification;
use plenosim::camera::{design_spc, Camera, DesignRequest, FocusSetting, Sensor};
use plenosim::optics::diffraction::{DiffractionMode, DiffractionSettings, DiffractionSites};
use plenosim::render::{render, RenderSettings, UniformEmitter};

const NM: f64 = 550.0;
const SPP: u32 = 128;

fn camera() -> Camera {
    let sensor = Sensor {
        width_px: 150,
        height_px: 150,
        s_px_mm: 0.002,
    };
    let mut req = DesignRequest::new(
        common::lens_rel(common::SIRONAR),
        common::lens(common::SIRONAR),
        FocusSetting::Distance(500.0),
        sensor,
    );
    req.f_number = Some(16.0);
    req.microlenses = 3;
    let mut file = design_spc(&req).expect("design").file;
    // Half the pupil: micro-images of half the cell's width.
    file.lens.f_number = 32.0;
    Camera::from_file(file, &common::root()).expect("camera")
}

/// The green channel of a white render with `mode` at the microlenses only.
fn white(camera: &Camera, mode: DiffractionMode) -> Vec<f64> {
    let settings = RenderSettings {
        spp: SPP,
        seed: 5,
        diffraction: DiffractionSettings {
            mode,
            sites: DiffractionSites {
                stop: false,
                mla: true,
            },
            wavelength_nm: Some(NM),
            ..DiffractionSettings::default()
        },
        ..RenderSettings::default()
    };
    let never = AtomicBool::new(false);
    let image = render(
        camera,
        &UniformEmitter([1.0; 3]),
        &settings,
        &|_| {},
        &never,
    )
    .unwrap();
    image.pixels.iter().map(|p| f64::from(p[1])).collect()
}

/// Probability of the sinc² pattern's offset x (density sin² x / (π x²)) in [x0, x1], by
/// Simpson's rule.
fn sinc2_mass(x0: f64, x1: f64) -> f64 {
    let density = |x: f64| {
        let s = if x.abs() < 1e-9 { 1.0 } else { x.sin() / x };
        s * s / std::f64::consts::PI
    };
    let n = 400;
    let h = (x1 - x0) / n as f64;
    let mut sum = density(x0) + density(x1);
    for k in 1..n {
        sum += density(x0 + k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
    }
    sum * h / 3.0
}

/// Azimuthal average about `(cx, cy)` (pixel-edge coordinates) of the pixels inside `cell`
/// (|dx|, |dy| < half, pixel centres), in bins of `bin` px: the profile from r = 0 outwards.
fn radial(img: &[f64], w: usize, (cx, cy): (f64, f64), half: f64, bin: f64) -> Vec<f64> {
    let bins = (half / bin) as usize;
    let (mut sum, mut count) = (vec![0.0; bins], vec![0usize; bins]);
    for (i, v) in img.iter().enumerate() {
        let (x, y) = ((i % w) as f64 + 0.5 - cx, (i / w) as f64 + 0.5 - cy);
        let k = ((x * x + y * y).sqrt() / bin) as usize;
        if x.abs() < half && y.abs() < half && k < bins {
            sum[k] += v;
            count[k] += 1;
        }
    }
    sum.iter()
        .zip(&count)
        .map(|(s, &c)| if c > 0 { s / c as f64 } else { f64::NAN })
        .collect()
}

/// The radius (px, bin centres) where the falling `profile` first drops below `level`,
/// interpolated linearly.
fn crossing(profile: &[f64], bin: f64, level: f64) -> f64 {
    let k = profile
        .iter()
        .position(|&v| v < level)
        .expect("profile crosses the level");
    assert!(k > 0, "profile starts below {level}");
    let (a, b) = (profile[k - 1], profile[k]);
    (k as f64 - 1.0 + (a - level) / (a - b) + 0.5) * bin
}

#[test]
fn micro_image_edge_follows_the_microlens_aperture_diffraction() {
    let camera = camera();
    let placed = camera.mla.expect("plenoptic");
    let (w, h) = (
        camera.sensor.width_px as usize,
        camera.sensor.height_px as usize,
    );
    let s_px = camera.sensor.s_px_mm;
    let d = placed.mla.diameter_mm;
    let z = (camera.sensor_z_mm - placed.back_z_mm).abs();
    // The microlens's first zero λ z / d in pixels: well above one pixel.
    let zero_px = NM * 1e-6 * z / d / s_px;
    assert!(zero_px > 3.0, "first zero {zero_px} px");
    // The central micro-image's cell (its MIC on the axis: an odd count of microlenses).
    let k = mic_magnification(&camera).expect("MIC magnification");
    let half = 0.5 * placed.mla.d_ml_mm * k / s_px;
    let centre = (0.5 * w as f64, 0.5 * h as f64);

    let off = white(&camera, DiffractionMode::Off);
    let airy = white(&camera, DiffractionMode::Airy);

    // Prediction: the off image inside the cell, convolved separably with the pixel-integrated
    // sinc² of scale s (mm). The kernel reaches past the cell's width, so it is exact there.
    let s = z * NM * 1e-6 / (std::f64::consts::TAU * 0.5 * d);
    let reach = (2.0 * half).ceil() as i64 + 2;
    let kernel: Vec<f64> = (-reach..=reach)
        .map(|n| sinc2_mass((n as f64 - 0.5) * s_px / s, (n as f64 + 0.5) * s_px / s))
        .collect();
    let inside = |i: usize| {
        let (x, y) = ((i % w) as f64 + 0.5, (i / w) as f64 + 0.5);
        (x - centre.0).abs() < half && (y - centre.1).abs() < half
    };
    let geometric: Vec<f64> = (0..w * h)
        .map(|i| if inside(i) { off[i] } else { 0.0 })
        .collect();
    let convolve = |img: &[f64], horizontal: bool| -> Vec<f64> {
        (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as i64, (i / w) as i64);
                kernel
                    .iter()
                    .enumerate()
                    .map(|(j, kv)| {
                        let o = j as i64 - reach;
                        let (xs, ys) = if horizontal { (x - o, y) } else { (x, y - o) };
                        if xs < 0 || ys < 0 || xs >= w as i64 || ys >= h as i64 {
                            0.0
                        } else {
                            kv * img[ys as usize * w + xs as usize]
                        }
                    })
                    .sum()
            })
            .collect()
    };
    let predicted = convolve(&convolve(&geometric, true), false);

    let bin = 1.0;
    let (p_off, p_airy, p_pred) = (
        radial(&off, w, centre, half, bin),
        radial(&airy, w, centre, half, bin),
        radial(&predicted, w, centre, half, bin),
    );
    // The geometric level: the off profile's mean inside r < 4 px.
    let core = (4.0 / bin) as usize;
    let level = p_off[..core].iter().sum::<f64>() / core as f64;
    assert!(level.is_finite() && level > 0.0, "core level {level}");
    let norm = |p: &[f64]| p.iter().map(|v| v / level).collect::<Vec<_>>();
    eprintln!(
        "profiles / level {level:.3e} (1 px bins):\noff  {:.3?}\nairy {:.3?}\npred {:.3?}",
        norm(&p_off),
        norm(&p_airy),
        norm(&p_pred)
    );
    // 10–90 % of each profile's own core level (diffraction sends ~9 % of the core's light
    // past the edge, so the airy core sits below the geometric one).
    let core_of = |p: &[f64]| p[..core].iter().sum::<f64>() / core as f64;
    let width = |p: &[f64]| {
        let c = core_of(p);
        crossing(p, bin, 0.1 * c) - crossing(p, bin, 0.9 * c)
    };
    let (w_off, w_airy, w_pred) = (width(&p_off), width(&p_airy), width(&p_pred));
    let r_edge = crossing(&p_off, bin, 0.5 * level);
    eprintln!(
        "first zero {zero_px:.2} px, edge radius {r_edge:.2} px of a {:.1} px cell; 10-90 % \
         widths: off {w_off:.2} px, airy {w_airy:.2} px, predicted {w_pred:.2} px",
        2.0 * half
    );
    // The micro-image is a disc well inside its cell, with a sharp geometric edge (the pixel's
    // own width, the 1 px bins and the microlens's aberrations: about two pixels).
    assert!(r_edge > 8.0 && r_edge < half - 8.0, "edge at {r_edge} px");
    assert!(w_off < 2.5, "off edge width {w_off} px");
    // Diffraction widens it several times, as predicted: within 5 % (noise of 128 spp on rings
    // of 40-80 pixels, the pixel-wise discretisation of the convolution; measured 1 %).
    assert!(w_pred > 3.0 * w_off, "predicted {w_pred} vs off {w_off}");
    assert!(
        (w_airy - w_pred).abs() < 0.05 * w_pred,
        "airy {w_airy} px vs predicted {w_pred} px"
    );
    // The whole profile across the edge, out to the cell's inscribed circle: within 2.5 % of the
    // geometric level (measured 0.4 %).
    let worst = p_airy
        .iter()
        .zip(&p_pred)
        .map(|(a, p)| (a - p).abs())
        .fold(0.0, f64::max);
    assert!(
        worst < 0.025 * level,
        "profile off by {worst} (level {level})"
    );
}
