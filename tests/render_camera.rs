//! Camera + renderer: conventional-camera imaging against paraxial magnification, SPC microlens image
//! centres against d_ML · (1 + f_m / (d − X)), determinism and resume, and impossible cameras.
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use plenosim::camera::raygen::{mic_magnification, mic_position_mm};
use plenosim::camera::{design_spc, Camera, CameraFile, DesignRequest, FocusSetting, Sensor};
use plenosim::render::{render, Image, RenderError, RenderSettings, SceneRadiance, UniformEmitter};

mod common;
use common::lanes::assert_lane_is;
use common::{lens, lens_rel, root, scene_z, spc, world};

fn settings(spp: u32) -> RenderSettings {
    RenderSettings {
        spp,
        seed: 1,
        tile_px: 16,
        ..RenderSettings::default()
    }
}

fn run(camera: &Camera, scene: &dyn SceneRadiance, s: &RenderSettings) -> Image {
    render(camera, scene, s, &|_| {}, &AtomicBool::new(false)).expect("render")
}

fn variance_of_laplacian(img: &[f64], w: usize, h: usize) -> f64 {
    let mut vals = Vec::new();
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let c = img[y * w + x];
            vals.push(
                img[y * w + x - 1]
                    + img[y * w + x + 1]
                    + img[(y - 1) * w + x]
                    + img[(y + 1) * w + x]
                    - 4.0 * c,
            );
        }
    }
    let m = vals.iter().sum::<f64>() / vals.len() as f64;
    vals.iter().map(|v| (v - m).powi(2)).sum::<f64>() / vals.len() as f64
}

#[test]
fn conventional_camera_images_at_paraxial_magnification_and_focuses() {
    let o_f = 500.0;
    let sensor = Sensor::new(200, 200, 0.02).unwrap();
    let camera = common::conventional("rodenstock-sironar-n-100mm-f5.6", o_f, 5.6, sensor);
    let m = camera.first_order.magnification;
    // A bright square spanning ~10 % of the field at the focus distance, on black.
    let side_image_px = 20.0;
    let side_obj = side_image_px * sensor.s_px_mm / m.abs();
    let z = scene_z(&camera, o_f);
    let square = world(&format!(
        "[[object]]\ntarget = \"plane\"\nsize_mm = {side_obj}\nemission = [1.0, 1.0, 1.0]\ntranslate = [0.0, 0.0, {z}]\n"
    ));
    let s = settings(64);
    let img = run(&camera, &square, &s);
    let white = run(&camera, &UniformEmitter([1.0; 3]), &s);
    // Flux-weighted centre and area of the white-normalised image.
    let (mut sum, mut sx, mut sy) = (0.0, 0.0, 0.0);
    for r in 0..200 {
        for c in 0..200 {
            let v = f64::from(img.get(c, r)[0]) / f64::from(white.get(c, r)[0]);
            sum += v;
            sx += v * (c as f64 + 0.5);
            sy += v * (r as f64 + 0.5);
        }
    }
    let (cx, cy) = (sx / sum, sy / sum);
    let side = sum.sqrt();
    println!(
        "centre ({cx:.4}, {cy:.4}) px, side {side:.4} px, paraxial {side_image_px} px (m = {m:.6})"
    );
    assert!(
        (cx - 100.0).abs() < 0.1 && (cy - 100.0).abs() < 0.1,
        "centre ({cx}, {cy})"
    );
    assert!(
        (side - side_image_px).abs() < 0.1,
        "side {side} vs {side_image_px}"
    );

    // A Siemens star at the focus distance is sharper than one 20 % nearer or farther. The variance of
    // the Laplacian is taken on 2 × 2-binned, white-normalised images: Monte Carlo noise is largest in
    // defocused images and would otherwise dominate the measure.
    let star_at = |o: f64| {
        let z = scene_z(&camera, o);
        let size = 60.0 * sensor.s_px_mm / m.abs() * o / o_f;
        let w = world(&format!("[[object]]\ntarget = \"siemens-star\"\nsize_mm = {size}\ntranslate = [0.0, 0.0, {z}]\n"));
        let img = run(&camera, &w, &settings(32));
        let norm = |c: usize, r: usize| f64::from(img.get(c, r)[0]) / f64::from(white.get(c, r)[0]);
        let binned: Vec<f64> = (0..100 * 100)
            .map(|k| {
                let (c, r) = (2 * (k % 100), 2 * (k / 100));
                (norm(c, r) + norm(c + 1, r) + norm(c, r + 1) + norm(c + 1, r + 1)) / 4.0
            })
            .collect();
        variance_of_laplacian(&binned, 100, 100)
    };
    let (near, focus, far) = (star_at(0.8 * o_f), star_at(o_f), star_at(1.2 * o_f));
    println!("variance of Laplacian: 0.8 o_f {near:.5}, o_f {focus:.5}, 1.2 o_f {far:.5}");
    assert!(focus > near && focus > far);
}

/// Measures MIC centroids from a white image: per microlens, the intensity centroid of a window of
/// one MIC pitch, re-centred twice on the previous estimate.
/// A microlens index and its measured MIC (continuous pixel coordinates).
type Mic = ((u32, u32), (f64, f64));

fn measured_mics(camera: &Camera, white: &Image) -> Vec<Mic> {
    let m = camera.mla.unwrap().mla;
    let k = mic_magnification(camera).unwrap();
    let pitch_px = m.d_ml_mm * k / camera.sensor.s_px_mm;
    let half = (pitch_px / 2.0).floor() as i64;
    let mut out = Vec::new();
    for j in 0..m.count_y {
        for i in 0..m.count_x {
            let p = mic_position_mm(camera, i, j).unwrap();
            let (mut c, mut r) = camera.sensor.pixel_coords(p.x, p.y);
            for _ in 0..3 {
                let (c0, r0) = (c.floor() as i64, r.floor() as i64);
                let (mut s, mut sc, mut sr) = (0.0, 0.0, 0.0);
                for rr in r0 - half..=r0 + half {
                    for cc in c0 - half..=c0 + half {
                        if rr < 0 || cc < 0 || rr >= white.height as i64 || cc >= white.width as i64
                        {
                            continue;
                        }
                        let v = f64::from(white.get(cc as usize, rr as usize)[0]);
                        s += v;
                        sc += v * (cc as f64 + 0.5);
                        sr += v * (rr as f64 + 0.5);
                    }
                }
                if s > 0.0 {
                    c = sc / s;
                    r = sr / s;
                }
            }
            out.push(((i, j), (c, r)));
        }
    }
    out
}

/// Max deviation (px) between measured MICs and the prediction c · (1 + f_m / (d − x)) over the
/// microlenses within `fraction` of the array's half-width from the centre.
fn mic_deviation(camera: &Camera, mics: &[Mic], x_mm: f64, fraction: f64) -> f64 {
    let m = camera.mla.unwrap().mla;
    let d = camera.d_mm().unwrap();
    let k = 1.0 + m.f_m_mm / (d - x_mm);
    let (ci, cj) = (
        f64::from(m.count_x - 1) / 2.0,
        f64::from(m.count_y - 1) / 2.0,
    );
    let mut worst: f64 = 0.0;
    for &((i, j), (c, r)) in mics {
        if (f64::from(i) - ci).abs() > fraction * ci || (f64::from(j) - cj).abs() > fraction * cj {
            continue;
        }
        let (x, y) = m.centre_mm(i, j);
        let (pc, pr) = camera.sensor.pixel_coords(x * k, y * k);
        worst = worst.max((pc - c).hypot(pr - r));
    }
    worst
}

#[test]
fn spc_mics_follow_the_exit_pupil_projection() {
    for (stem, f_number) in [
        ("rodenstock-sironar-n-100mm-f5.6", 5.6),
        ("zeiss-batis-85mm-f1.8", 5.87),
    ] {
        let camera = spc(
            stem,
            FocusSetting::INFINITY,
            Some(f_number),
            Sensor::preset("paper").unwrap(),
            129,
        );
        let spp: u32 = std::env::var("MIC_SPP")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(8);
        let white = run(&camera, &UniformEmitter([1.0; 3]), &settings(spp));
        let mics = measured_mics(&camera, &white);
        let x = camera.first_order.x_mm;
        let with_x = mic_deviation(&camera, &mics, x, 0.25);
        let with_x0 = mic_deviation(&camera, &mics, 0.0, 0.25);
        let whole = mic_deviation(&camera, &mics, x, 1.0);
        println!(
            "{stem}: X = {x:.3} mm; max MIC deviation, central 25 %: {with_x:.4} px (X = 0 model: {with_x0:.4} px); whole array: {whole:.4} px"
        );
        assert!(with_x < 0.2, "{stem}: {with_x} px");
        if x.abs() > 20.0 {
            assert!(
                with_x0 > 5.0 * with_x.max(0.2),
                "{stem}: X = 0 model off by only {with_x0} px"
            );
        }
    }
}

#[test]
fn tilted_mla_moves_the_mics_as_the_chief_rays_predict() {
    let untilted = spc(
        "rodenstock-sironar-n-100mm-f5.6",
        FocusSetting::INFINITY,
        Some(5.6),
        Sensor::preset("paper").unwrap(),
        129,
    );
    let tilt = [0.0, 0.0055];
    let mut file = untilted.file.clone();
    file.mla.as_mut().unwrap().mla.tilt_rad = tilt;
    let tilted = Camera::from_file(file, &root()).unwrap();
    let mics = |camera: &Camera| {
        let white = run(camera, &UniformEmitter([1.0; 3]), &settings(4));
        measured_mics(camera, &white)
    };
    let (before, after) = (mics(&untilted), mics(&tilted));
    // What the tilt changes, measured and predicted by the chief ray through the tilted microlens's
    // principal points (the exit pupil drift with field that the X model misses cancels out).
    let m = untilted.mla.unwrap().mla;
    let (ci, cj): (f64, f64) = (
        f64::from(m.count_x - 1) / 2.0,
        f64::from(m.count_y - 1) / 2.0,
    );
    let (mut worst, mut largest_shift) = (0.0f64, 0.0f64);
    // Least-squares slope of measured on predicted shift, and the residual, over the inner 80 %.
    let (mut mp, mut pp, mut n) = (0.0, 0.0, 0.0);
    let mut inner: Vec<(glam::DVec2, glam::DVec2)> = Vec::new();
    for (&((i, j), m0), &(_, m1)) in before.iter().zip(&after) {
        let p0 = mic_position_mm(&untilted, i, j).unwrap();
        let p1 = mic_position_mm(&tilted, i, j).unwrap();
        let s = untilted.sensor.s_px_mm;
        let predicted = (p1 - p0) / s;
        let measured = glam::DVec2::new(m1.0 - m0.0, -(m1.1 - m0.1));
        worst = worst.max((measured - predicted).length());
        if (f64::from(i) - ci).abs() <= 0.8 * ci && (f64::from(j) - cj).abs() <= 0.8 * cj {
            mp += measured.dot(predicted);
            pp += predicted.dot(predicted);
            n += 1.0;
            inner.push((measured, predicted));
        }
        largest_shift = largest_shift.max(predicted.length());
    }
    let slope = mp / pp;
    let rms = (inner
        .iter()
        .map(|(m, p)| (*m - *p).length_squared())
        .sum::<f64>()
        / n)
        .sqrt();
    println!(
        "tilt {tilt:?} rad: predicted MIC shift up to {largest_shift:.3} px; inner 80 %: measured/predicted slope {slope:.4}, residual RMS {rms:.4} px; whole array: max |measured − predicted| {worst:.4} px"
    );
    assert!(
        largest_shift > 0.5,
        "the test tilt should move MICs by more than half a pixel"
    );
    // The chief-ray model explains the shift (a missing or mirrored tilt gives slope 0 or −1); at
    // the rim the outer micro-images are vignetted and cut by the sensor edge, so the worst single
    // MIC is looser. (The Sironar's exit pupil barely moves with field; for the Batis, whose pupil
    // drifts, the same fit gives a slope of 0.83 against the paraxial pupil.)
    assert!((slope - 1.0).abs() < 0.1, "slope {slope}");
    assert!(rms < 0.1, "{rms} px");
    assert!(worst < 1.0, "{worst} px");
    // A tilt whose micro-images would spill into their neighbours is refused before rendering.
    let mut file = untilted.file.clone();
    file.mla.as_mut().unwrap().mla.tilt_rad = [0.0, 0.05];
    let e = Camera::from_file(file, &root()).unwrap_err().to_string();
    assert!(e.contains("tilt_rad") && e.contains("gap"), "{e}");
}

#[test]
fn renders_are_bit_identical_across_threads_and_resume() {
    let camera = spc(
        "rodenstock-sironar-n-100mm-f5.6",
        FocusSetting::Distance(500.0),
        Some(5.6),
        Sensor::preset("paper-small").unwrap(),
        43,
    );
    let z = scene_z(&camera, 500.0);
    let star = world(&format!(
        "[[object]]\ntarget = \"siemens-star\"\nsize_mm = 60\ntranslate = [0.0, 0.0, {z}]\n"
    ));
    let s = settings(4);
    let pool1 = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let pool2 = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let one = pool1.install(|| run(&camera, &star, &s));
    let two = pool2.install(|| run(&camera, &star, &s));
    assert!(one.pixels.iter().any(|p| p[0] > 0.0));
    assert_eq!(one, two);

    // Interrupt after a few tiles, then resume from the checkpoint.
    let dir = tempfile::tempdir().unwrap();
    let ckpt = dir.path().join("raw.exr.ckpt");
    let mut s2 = s.clone();
    s2.checkpoint = Some(ckpt.clone());
    s2.checkpoint_interval_s = 0.0;
    s2.inputs_hash = "test-inputs".into();
    let cancel = AtomicBool::new(false);
    let tiles = AtomicUsize::new(0);
    let r = pool2.install(|| {
        render(
            &camera,
            &star,
            &s2,
            &|_| {
                if tiles.fetch_add(1, Ordering::Relaxed) >= 20 {
                    cancel.store(true, Ordering::Relaxed);
                }
            },
            &cancel,
        )
    });
    assert!(matches!(r, Err(RenderError::Interrupted { .. })), "{r:?}");
    assert!(ckpt.exists());
    s2.resume = true;
    let resumed = pool1.install(|| run(&camera, &star, &s2));
    assert_eq!(resumed, one);
    // A checkpoint of other inputs is refused.
    let mut other = s2.clone();
    other.inputs_hash = "other".into();
    let err = render(&camera, &star, &other, &|_| {}, &AtomicBool::new(false)).unwrap_err();
    assert!(err.to_string().contains("other inputs"), "{err}");
}

#[test]
fn impossible_cameras_fail_before_rendering() {
    let stem = "rodenstock-sironar-n-100mm-f5.6";
    let mut req = DesignRequest::new(
        lens_rel(stem),
        lens(stem),
        FocusSetting::INFINITY,
        Sensor::preset("paper-small").unwrap(),
    );
    req.microlenses = 43;
    let good: CameraFile = design_spc(&req).unwrap().file;
    Camera::from_file(good.clone(), &root()).unwrap();

    let mut behind = good.clone();
    behind.mla.as_mut().unwrap().mla_to_sensor_mm = -0.5;
    let e = Camera::from_file(behind, &root()).unwrap_err().to_string();
    assert!(e.contains("mla_to_sensor_mm"), "{e}");

    let mut fast = good.clone();
    fast.lens.f_number = 0.3;
    let e = Camera::from_file(fast, &root()).unwrap_err().to_string();
    assert!(e.contains("f_number") && e.contains("cannot be set"), "{e}");

    let mut empty = good.clone();
    empty.sensor.width_px = 0;
    let e = Camera::from_file(empty, &root()).unwrap_err().to_string();
    assert!(e.contains("zero pixels"), "{e}");

    let mut missing = good;
    missing.lens.file = PathBuf::from("lenses/no-such-lens.toml");
    let e = Camera::from_file(missing, &root()).unwrap_err().to_string();
    assert!(e.contains("no-such-lens.toml"), "{e}");

    let e = Camera::load(Path::new("/nonexistent/camera.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent/camera.toml"), "{e}");
}

/// The renderer's vectorised microlens step (untilted rectangular array) repeats the per-sample
/// one bit for bit: rays, weights and losses, thick and thin, rotated or not, on and off the array.
#[test]
// lanes index several structure-of-arrays fields at once
#[allow(clippy::needless_range_loop)]
fn block_microlens_step_matches_the_per_sample_one() {
    use plenosim::camera::raygen::{RayGenerator, SampleBlock, SampleLoss};
    use plenosim::camera::MicrolensModel;
    use plenosim::optics::batch::f64x::Block;
    use plenosim::optics::batch::BLOCK;
    let base = spc(
        "rodenstock-sironar-n-100mm-f5.6",
        FocusSetting::INFINITY,
        Some(5.6),
        Sensor::preset("paper").unwrap(),
        43,
    );
    let mut rng = 0x2545_f491_4f6c_dd1d_u64;
    let mut next = move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 11) as f64 / (1u64 << 53) as f64
    };
    let (half_w, half_h) = (
        0.6 * base.sensor.width_px as f64 * base.sensor.s_px_mm,
        0.6 * base.sensor.height_px as f64 * base.sensor.s_px_mm,
    );
    let mut counts = [0usize; 3];
    for (model, rotation_rad) in [
        (MicrolensModel::Thick, 0.0),
        (MicrolensModel::Thick, 0.013),
        (MicrolensModel::Thin, 0.0),
        (MicrolensModel::Thin, -0.02),
    ] {
        let mut camera = base.clone();
        let placed = camera.mla.as_mut().unwrap();
        placed.mla.model = model;
        placed.mla.rotation_rad = rotation_rad;
        let generator = RayGenerator::new(&camera);
        for _ in 0..8 {
            let mut samples = SampleBlock::default();
            for l in 0..BLOCK {
                // past the array's edge too (1.2 × the sensor), and now and then on a cell border
                samples.x_mm[l] = (2.0 * next() - 1.0) * half_w;
                samples.y_mm[l] = (2.0 * next() - 1.0) * half_h;
                (samples.u[l], samples.v[l]) = (next(), if l % 17 == 0 { 0.0 } else { next() });
            }
            let mut block = Block::default();
            let mut weight = [f64::NAN; BLOCK];
            generator.to_main_lens_block(&samples, BLOCK, &mut block, &mut weight);
            for l in 0..BLOCK {
                let xy = glam::DVec2::new(samples.x_mm[l], samples.y_mm[l]);
                let uv = glam::DVec2::new(samples.u[l], samples.v[l]);
                let want = generator.to_main_lens(xy, uv);
                counts[match &want {
                    Ok(_) => 0,
                    Err(loss) => 1 + usize::from(*loss == SampleLoss::MlaTir),
                }] += 1;
                assert_lane_is(&block, &weight, l, &want, &format!("{model:?} lane {l}"));
            }
        }
    }
    // both outcomes occur (about a third of the points lie off the array)
    assert!(counts[0] > 2000 && counts[1] > 500, "{counts:?}");
}
