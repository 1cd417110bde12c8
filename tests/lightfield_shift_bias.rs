//! The shift search's bias on aliased views (issue 23, item 4: the "image processing" term).
//!
//! A synthetic light field of the same Siemens star Experiment II renders (8 sectors, 4 bright,
//! edges along the axes and the diagonals, centred on a view pixel), built here independently of
//! the code under test with an exactly known disparity `D` (px per view step): view `(k, l)`
//! pixel `(i, j)` is the star integrated over the pixel's footprint at
//! `(i − c − D·(k − kc), j − c − D·(l − lc))` — one microlens wide (the pixel integrates over its
//! microlens) convolved with `|D|` (the pixel's sub-aperture, one view step wide, spreads the
//! defocused object by `D`), per axis. Each view pixel is one microlens, so the star's edges alias.
//!
//! The search runs with Experiment II's options (`measure.rs`: phase-shift refocus, variance of
//! the Laplacian, coarse step 0.05 px, tolerance 1e-4 px, the range of targets |S| ≤ 0.8 px
//! padded by 0.41 px). Without a pre-filter the estimate is pushed away from shifts at which the
//! outer views move by whole pixels (S = 0, ±0.5), by up to ±0.03 px: the same function of S the
//! paper-scale budget shows for every lens. The Gaussian pre-filter (σ = 2 px) removes most of it.
//!
//! `cargo test --test lightfield_shift_bias -- --ignored --nocapture` prints the error against S
//! (environment: `BIAS_N` view size, `BIAS_MODE` area|point|smooth, `BIAS_SIGMA` pre-filter σ,
//! `BIAS_STEP`, `BIAS_NOISE`).
use plenosim::experiments::measure::DEFAULT_PREFILTER_SIGMA_PX;
use plenosim::lightfield::synthetic::{light_field_with_disparity, SplitMix64, Texture};
use plenosim::lightfield::{search_shift, LightField, SearchOptions, ShiftRange};

/// Views per axis (Experiment II decodes 5).
const VIEWS: usize = 5;

/// The star's value at `(x, y)` (px from its centre): sector `floor(φ / 45°)`, bright if odd.
fn star(x: f64, y: f64) -> f64 {
    let mut phi = y.atan2(x);
    if phi < 0.0 {
        phi += std::f64::consts::TAU;
    }
    let sector = (phi / std::f64::consts::FRAC_PI_4).floor() as i64;
    if sector.rem_euclid(2) == 1 {
        1.0
    } else {
        0.0
    }
}

/// Distance from `(x, y)` to the nearest of the star's four edge lines (0°, 45°, 90°, 135°).
fn edge_distance(x: f64, y: f64) -> f64 {
    let h = std::f64::consts::FRAC_1_SQRT_2;
    [y.abs(), x.abs(), ((x - y) * h).abs(), ((x + y) * h).abs()]
        .into_iter()
        .fold(f64::INFINITY, f64::min)
}

/// How a view pixel samples the star.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Sampling {
    /// Microlens area (1 px box) convolved with the sub-aperture spread (|D| box), per axis.
    Area,
    /// The star at the pixel centre.
    Point,
}

/// The view pixel centred at `(x, y)` of a light field with disparity `d`.
fn pixel(x: f64, y: f64, d: f64, sampling: Sampling) -> f64 {
    if sampling == Sampling::Point {
        return star(x, y);
    }
    let reach = (0.5 + 0.5 * d.abs()) * std::f64::consts::SQRT_2 + 1e-9;
    if edge_distance(x, y) > reach {
        return star(x, y);
    }
    const NA: usize = 8;
    let nb = if d == 0.0 { 1 } else { 5 };
    let mut sum = 0.0;
    for ay in 0..NA {
        for ax in 0..NA {
            for by in 0..nb {
                for bx in 0..nb {
                    let a = |q: usize, n: usize| (q as f64 + 0.5) / n as f64 - 0.5;
                    sum += star(x + a(ax, NA) + d * a(bx, nb), y + a(ay, NA) + d * a(by, nb));
                }
            }
        }
    }
    sum / (NA * NA * nb * nb) as f64
}

/// An `n × n × 5 × 5` light field of the star with disparity `d` (light-field sign: view `k`
/// sees the star displaced by `+d·(k − kc)`), plus Gaussian noise `noise`.
fn star_light_field(n: usize, d: f64, sampling: Sampling, noise: f64) -> LightField {
    let c = (n as f64 - 1.0) / 2.0;
    let kc = (VIEWS as f64 - 1.0) / 2.0;
    let mut rng = SplitMix64::new(7);
    LightField::from_fn(n, n, VIEWS, VIEWS, 1, |_, i, j, k, l| {
        let x = i as f64 - c - d * (k as f64 - kc);
        let y = j as f64 - c - d * (l as f64 - kc);
        let v = pixel(x, y, d, sampling);
        (v + if noise > 0.0 {
            noise * rng.gaussian()
        } else {
            0.0
        }) as f32
    })
    .unwrap()
}

/// Experiment II's search options (`measure::shift_search_options` for targets |S| ≤ 0.8 px).
fn experiment_options(prefilter_sigma_px: Option<f64>) -> SearchOptions {
    let margin = 0.25 + 0.1 * 1.6;
    SearchOptions {
        prefilter_sigma_px,
        ..SearchOptions::new(ShiftRange::new(-0.8 - margin, 0.8 + margin).unwrap())
    }
}

fn error_px(lf: &LightField, d: f64, prefilter_sigma_px: Option<f64>) -> f64 {
    search_shift(lf, &experiment_options(prefilter_sigma_px))
        .unwrap()
        .shift_px
        - d
}

/// Disparities where the paper-scale budget shows its largest image-processing terms (light-field
/// sign; S_paper = −D): just either side of 0 and of ±0.5, and 0 itself.
const PROBES: [f64; 5] = [-0.12, -0.02, 0.1, 0.44, -0.56];

#[test]
fn unfiltered_laplacian_is_biased_and_prefilter_removes_most_of_it() {
    // 63 px views (the paper's are 127): a smaller scoring region leaves more residual than the
    // study's 0.0017 px mean at 127 px.
    let n = 63;
    let (mut raw, mut filtered) = (Vec::new(), Vec::new());
    for &d in &PROBES {
        let lf = star_light_field(n, d, Sampling::Area, 0.0);
        raw.push(error_px(&lf, d, None));
        filtered.push(error_px(&lf, d, Some(DEFAULT_PREFILTER_SIGMA_PX)));
    }
    println!("D {PROBES:?}\nunfiltered {raw:.5?}\npre-filtered {filtered:.5?}");
    let worst = |v: &[f64]| v.iter().fold(0.0f64, |m, e| m.max(e.abs()));
    let mean = |v: &[f64]| v.iter().map(|e| e.abs()).sum::<f64>() / v.len() as f64;
    assert!(
        worst(&raw) > 0.02,
        "the paper's measure on the aliased star: worst |error| {:.4} px (expected > 0.02)",
        worst(&raw)
    );
    assert!(
        worst(&filtered) < 0.25 * worst(&raw) && mean(&filtered) < 0.003,
        "pre-filtered (σ = {DEFAULT_PREFILTER_SIGMA_PX} px): worst {:.5}, mean {:.5} px \
         (unfiltered worst {:.5})",
        worst(&filtered),
        mean(&filtered),
        worst(&raw)
    );
}

#[test]
fn prefilter_keeps_band_limited_light_fields_exact() {
    // The smooth star of `synthetic` has no aliased band: both estimators find D to 1e-3 px.
    for &d in &[-0.37, 0.13, 0.61] {
        let tex = Texture::Star {
            spokes: 8,
            r0_px: 6.0,
        };
        let lf = light_field_with_disparity(63, VIEWS, 1, d, tex, 0.0, 1).unwrap();
        for sigma in [None, Some(DEFAULT_PREFILTER_SIGMA_PX)] {
            let e = error_px(&lf, d, sigma);
            assert!(e.abs() < 1e-3, "smooth star, D = {d}, σ {sigma:?}: {e:+.5}");
        }
    }
}

#[test]
#[ignore = "study: prints the error against S (a minute)"]
fn study_error_against_shift() {
    let env = |k: &str, def: &str| std::env::var(k).unwrap_or_else(|_| def.to_string());
    let n: usize = env("BIAS_N", "127").parse().unwrap();
    let sampling = match env("BIAS_MODE", "area").as_str() {
        "point" => Some(Sampling::Point),
        "smooth" => None,
        _ => Some(Sampling::Area),
    };
    let sigma: f64 = env("BIAS_SIGMA", "0").parse().unwrap();
    let sigma = (sigma > 0.0).then_some(sigma);
    let step: f64 = env("BIAS_STEP", "0.02").parse().unwrap();
    let noise: f64 = env("BIAS_NOISE", "0").parse().unwrap();
    let steps = (0.8 / step).round() as i64;
    let (mut sum_abs, mut sum, mut count) = (0.0, 0.0, 0);
    println!("S_paper,D_lf,error_paper_px");
    for q in -steps..=steps {
        let s_paper = q as f64 * step;
        let d = -s_paper;
        let lf = match sampling {
            Some(smp) => star_light_field(n, d, smp, noise),
            None => light_field_with_disparity(
                n,
                VIEWS,
                1,
                d,
                Texture::Star {
                    spokes: 4,
                    r0_px: 4.0,
                },
                noise,
                1,
            )
            .unwrap(),
        };
        // paper sign: S_meas − S = −(D_meas − D)
        let e = -error_px(&lf, d, sigma);
        sum_abs += e.abs();
        sum += e;
        count += 1;
        println!("{s_paper:+.3},{d:+.3},{e:+.5}");
    }
    println!(
        "mean |error| {:.5} px, signed mean {:+.5} px over {count} shifts",
        sum_abs / count as f64,
        sum / count as f64
    );
}
