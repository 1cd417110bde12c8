//! Decoding synthetic raw images with known MICs: a regular grid on pixel centres (exact
//! extraction) and a grid rotated by 0.5° with a sub-pixel offset (interpolated extraction).
use plenosim::lightfield::decode::{decode_raw, ExtractionMode};
use plenosim::lightfield::{DecodeOptions, Decoder, Interpolation, LightField, PlanarImage};

const PITCH: f64 = 9.0;
const SIZE: usize = 405; // 45 × 45 microlens images

/// Known lattice: centre of lens (a, b) = c0 + R(θ)·(a, b)·pitch.
struct Truth {
    c0: [f64; 2],
    theta: f64,
}

impl Truth {
    /// The grid on pixel centres: MIC (0, 0) at pixel (202, 202), no rotation.
    fn regular() -> Self {
        Self {
            c0: [202.0, 202.0],
            theta: 0.0,
        }
    }
    fn centre(&self, a: i64, b: i64) -> [f64; 2] {
        let (s, c) = self.theta.sin_cos();
        let (x, y) = (a as f64 * PITCH, b as f64 * PITCH);
        [self.c0[0] + c * x - s * y, self.c0[1] + s * x + c * y]
    }
    /// Nearest lens and the offset from its MIC in the lattice frame.
    fn locate(&self, x: f64, y: f64) -> (i64, i64, f64, f64) {
        let (s, c) = self.theta.sin_cos();
        let (dx, dy) = (x - self.c0[0], y - self.c0[1]);
        let (u, v) = ((c * dx + s * dy) / PITCH, (-s * dx + c * dy) / PITCH);
        let (a, b) = (u.round() as i64, v.round() as i64);
        (a, b, (u - a as f64) * PITCH, (v - b as f64) * PITCH)
    }
}

/// Light field carried by the raw: per lens a base value, smooth in the angular offset.
fn g(a: i64, b: i64, du: f64, dv: f64) -> f64 {
    0.4 + 0.2 * (0.7 * a as f64 + 0.3 * b as f64).sin() + 0.03 * du - 0.02 * dv + 0.002 * du * du
}

fn white_at(du: f64, dv: f64) -> f64 {
    let r = du.hypot(dv);
    0.1 + if r < 4.4 {
        0.5 + 0.5 * (std::f64::consts::PI * r / 4.4).cos()
    } else {
        0.0
    }
}

fn images(t: &Truth) -> (PlanarImage, PlanarImage) {
    let mut white = Vec::with_capacity(SIZE * SIZE);
    let mut raw = Vec::with_capacity(SIZE * SIZE);
    for y in 0..SIZE {
        for x in 0..SIZE {
            let (a, b, du, dv) = t.locate(x as f64, y as f64);
            let w = white_at(du, dv) as f32;
            white.push(w);
            raw.push(w * g(a, b, du, dv) as f32);
        }
    }
    (
        PlanarImage::new(SIZE, SIZE, 1, raw).unwrap(),
        PlanarImage::new(SIZE, SIZE, 1, white).unwrap(),
    )
}

/// Max MIC error and the lattice index of light-field lens (0, 0).
fn check_mics(dec: &Decoder, t: &Truth) -> (f64, i64, i64) {
    let (ni, nj, _) = dec.shape();
    let p = dec.mic_px(0, 0);
    let (a0, b0, _, _) = t.locate(p[0], p[1]);
    let mut worst: f64 = 0.0;
    for j in 0..nj {
        for i in 0..ni {
            let got = dec.mic_px(i, j);
            let want = t.centre(a0 + i as i64, b0 + j as i64);
            worst = worst.max((got[0] - want[0]).hypot(got[1] - want[1]));
        }
    }
    (worst, a0, b0)
}

/// Max relative error of channel `ch` of an exact 45 × 45 × 9 × 9 decode against `factor · g`,
/// light-field lens (0, 0) being lattice lens (a0, b0).
fn max_relative_error(lf: &LightField, ch: usize, (a0, b0): (i64, i64), factor: f64) -> f64 {
    let mut worst: f64 = 0.0;
    for l in 0..9 {
        for k in 0..9 {
            for j in 0..45 {
                for i in 0..45 {
                    let want =
                        factor * g(a0 + i as i64, b0 + j as i64, k as f64 - 4.0, l as f64 - 4.0);
                    let got = lf.get(ch, i, j, k, l) as f64;
                    worst = worst.max((got - want).abs() / want.abs());
                }
            }
        }
    }
    worst
}

#[test]
fn regular_grid_on_pixel_centres_decodes_exactly() {
    let t = Truth::regular();
    let (raw, white) = images(&t);
    let (lf, dec) = decode_raw(&raw, &white, &DecodeOptions::default()).unwrap();
    let g_ = dec.grid();
    println!(
        "grid: pitch {:.6} px, rotation {:.3e} rad, rms {:.2e} px",
        g_.pitch_px, g_.rotation_rad, g_.rms_residual_px
    );
    assert_eq!(dec.mode(), ExtractionMode::Exact);
    assert_eq!((lf.n_k(), lf.n_l()), (9, 9));
    assert_eq!((lf.n_i(), lf.n_j()), (45, 45));
    let (mic_err, a0, b0) = check_mics(&dec, &t);
    println!("regular grid: max MIC error {mic_err:.2e} px");
    assert!(mic_err < 0.01, "{mic_err}");
    let worst = max_relative_error(&lf, 0, (a0, b0), 1.0);
    println!("regular grid: max relative light-field error {worst:.2e}");
    assert!(worst < 1e-6, "{worst}"); // only f32 rounding of (white·g)·(1/white)
}

#[test]
fn rotated_grid_recovers_mics_and_light_field_to_interpolation_accuracy() {
    let t = Truth {
        c0: [202.3, 201.6],
        theta: 0.5f64.to_radians(),
    };
    let (raw, white) = images(&t);
    for (interp, reach, tol) in [
        (Interpolation::Auto, 3usize, 1e-3),
        (Interpolation::Bicubic, 2, 1e-4),
    ] {
        let opts = DecodeOptions {
            interpolation: interp,
            ..Default::default()
        };
        let (lf, dec) = decode_raw(&raw, &white, &opts).unwrap();
        let g_ = dec.grid();
        assert!(
            (g_.rotation_rad - t.theta).abs() < 1e-4,
            "rotation {}",
            g_.rotation_rad
        );
        assert!((g_.pitch_px - PITCH).abs() < 1e-3, "pitch {}", g_.pitch_px);
        assert_ne!(dec.mode(), ExtractionMode::Exact);
        let (mic_err, a0, b0) = check_mics(&dec, &t);
        println!(
            "rotated grid ({interp:?}): max MIC error {mic_err:.2e} px, {} lenses",
            g_.lenses_used
        );
        assert!(mic_err < 0.01, "{mic_err}");
        // Compare the views whose interpolation taps stay inside one microlens image.
        let mut worst: f64 = 0.0;
        for l in 4 - reach..=4 + reach {
            for k in 4 - reach..=4 + reach {
                for j in 0..lf.n_j() {
                    for i in 0..lf.n_i() {
                        let want = g(a0 + i as i64, b0 + j as i64, k as f64 - 4.0, l as f64 - 4.0);
                        worst = worst.max((lf.get(0, i, j, k, l) as f64 - want).abs());
                    }
                }
            }
        }
        println!("rotated grid ({interp:?}): max light-field error {worst:.2e} (views |k−kc|,|l−lc| ≤ {reach})");
        assert!(worst < tol, "{interp:?}: {worst}");
    }
}

#[test]
fn mismatched_or_bad_inputs_fail_clearly() {
    let t = Truth::regular();
    let (raw, white) = images(&t);
    let small = PlanarImage::new(200, 200, 1, vec![0.5; 40_000]).unwrap();
    let e = decode_raw(&small, &white, &DecodeOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("white image is 405×405") && e.contains("200×200"),
        "{e}"
    );
    let dec = Decoder::from_white(&white, &DecodeOptions::default()).unwrap();
    assert!(dec
        .decode(&small)
        .unwrap_err()
        .to_string()
        .contains("white image is"));
    let mut nan = raw.clone();
    nan.data[1000] = f32::NAN;
    let e = dec.decode(&nan).unwrap_err().to_string();
    assert!(e.contains("raw image") && e.contains("not finite"), "{e}");
    let flat = PlanarImage::new(405, 405, 1, vec![1.0; 405 * 405]).unwrap();
    let e = Decoder::from_white(&flat, &DecodeOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("MIC"), "{e}");
    let e = Decoder::from_white(
        &white,
        &DecodeOptions {
            views: Some(8),
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("views"), "{e}");
    assert!(PlanarImage::new(10, 10, 1, vec![0.0; 99]).is_err());
}

#[test]
fn exact_decode_normalises_each_channel_by_its_own_white() {
    // RGB raw over a one-channel white (every channel shares it) and over an RGB white with
    // channel c = 2^c · white (each channel has its own): lf channel c must come out as
    // (c + 1)·g and g / 2^c.
    let t = Truth::regular();
    let (raw, white) = images(&t);
    let stack = |planes: [Vec<f32>; 3]| PlanarImage::new(SIZE, SIZE, 3, planes.concat()).unwrap();
    let scaled = |img: &PlanarImage, s: f32| img.data.iter().map(|v| v * s).collect::<Vec<_>>();
    let opts = DecodeOptions {
        white_floor: 1e-6,
        ..Default::default()
    };
    let cases = [
        (
            stack([scaled(&raw, 1.0), scaled(&raw, 2.0), scaled(&raw, 3.0)]),
            white.clone(),
            [1.0, 2.0, 3.0],
        ),
        (
            stack([raw.data.clone(), raw.data.clone(), raw.data.clone()]),
            stack([
                scaled(&white, 1.0),
                scaled(&white, 2.0),
                scaled(&white, 4.0),
            ]),
            [1.0, 0.5, 0.25],
        ),
    ];
    for (raw3, white_n, factor) in cases {
        let (lf, dec) = decode_raw(&raw3, &white_n, &opts).unwrap();
        assert_eq!(dec.mode(), ExtractionMode::Exact);
        let (_, a0, b0) = check_mics(&dec, &t);
        let worst = factor
            .iter()
            .enumerate()
            .map(|(ch, &f)| max_relative_error(&lf, ch, (a0, b0), f))
            .fold(0.0, f64::max);
        println!(
            "{}-channel white: max relative error {worst:.2e}",
            white_n.channels
        );
        assert!(worst < 1e-6, "{worst}");
    }
}

#[test]
fn exact_decode_flags_non_finite_samples_only() {
    // 7 views on a 9 px pitch: a 2 px gap between microlens images that the light field never reads
    let t = Truth::regular();
    let (raw, white) = images(&t);
    let opts = DecodeOptions {
        views: Some(7),
        ..Default::default()
    };
    let dec = Decoder::from_white(&white, &opts).unwrap();
    assert_eq!(dec.mode(), ExtractionMode::Exact);
    let (i, j) = (5, 7);
    let mic = dec.mic_px(i, j);
    let (x, y) = (mic[0].round() as usize, mic[1].round() as usize);
    let with_nan = |x: usize, y: usize| {
        let mut r = raw.clone();
        r.data[y * SIZE + x] = f32::NAN;
        r
    };
    // in the gap, 4 px right of the MIC: not a sample
    let lf = dec.decode(&with_nan(x + 4, y)).unwrap();
    assert!(lf.data().iter().all(|v| v.is_finite()));
    // 3 px right, 2 px up: view (k, l) = (3 + 3, −2 + 3) of lens (i, j)
    let Err(e) = dec.decode(&with_nan(x + 3, y - 2)) else {
        panic!("a NaN sample decoded without an error");
    };
    let e = e.to_string();
    assert!(
        e.contains("(i, j, k, l) = (5, 7, 6, 1), channel 0 is not finite"),
        "{e}"
    );
}
