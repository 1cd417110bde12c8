//! The direct quantile tables that the diffraction draws use, against closed forms independent of
//! every table: the Airy radius's CDF 1 − J₀(x)² − J₁(x)² (Rayleigh; J₀, J₁ from `puruspe`) and
//! the sinc² axis's (2/π) (Si(2X) − sin² X / X) with Si from its own series and asymptotic
//! expansion here (Abramowitz & Stegun 5.2.14, 5.2.8, 5.2.34–35), by Kolmogorov–Smirnov distance;
//! and against the exact inverse of the tabulated CDF they are built from, draw by draw.
use plenosim::optics::diffraction::quantile::{MAX_SPLIT, TOL_STEPS, TOP};
use plenosim::optics::diffraction::{airy, sinc};
use std::f64::consts::{FRAC_2_PI, FRAC_PI_2};

/// Rayleigh's encircled energy of the Airy pattern.
fn airy_cdf(x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let (j0, j1) = (puruspe::Jn(0, x), puruspe::Jn(1, x));
    1.0 - j0 * j0 - j1 * j1
}

/// The sine integral Si(z), z ≥ 0: the power series below 24 (terms up to 1e9 against a sum of
/// order 1: about 1e-8 absolute), above it π/2 − f cos z − g sin z with the auxiliary functions'
/// asymptotic series, summed to their smallest term (below 1e-9 there).
fn si(z: f64) -> f64 {
    if z < 24.0 {
        // p_n = (−1)^n z^(2n+1) / (2n+1)!, Si = Σ p_n / (2n + 1)
        let (mut p, mut sum, mut n) = (z, z, 0u32);
        loop {
            p *= -z * z / (f64::from(2 * n + 2) * f64::from(2 * n + 3));
            n += 1;
            let t = p / f64::from(2 * n + 1);
            sum += t;
            if t.abs() < 1e-18 {
                return sum;
            }
        }
    }
    // f ~ (1/z) Σ (−1)^n (2n)! / z^(2n), g ~ (1/z²) Σ (−1)^n (2n+1)! / z^(2n)
    let (mut f, mut g) = (0.0, 0.0);
    let (mut tf, mut tg) = (1.0 / z, 1.0 / (z * z));
    for n in 0..40u32 {
        f += tf;
        g += tg;
        let (a, b) = (f64::from(2 * n + 1), f64::from(2 * n + 2));
        let (nf, ng) = (-tf * a * b / (z * z), -tg * b * (b + 1.0) / (z * z));
        if nf.abs() > tf.abs() || ng.abs() > tg.abs() {
            break;
        }
        (tf, tg) = (nf, ng);
    }
    FRAC_PI_2 - f * z.cos() - g * z.sin()
}

/// The fraction of a square aperture's light per axis within |x| < X.
fn sinc_cdf(x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let s = x.sin();
    FRAC_2_PI * (si(2.0 * x) - s * s / x)
}

/// Beyond the tables' last node x = 200 the samplers draw the 1/x envelope of the tail, its
/// oscillation averaged: for the Airy pattern, Hankel's expansions give 1 − L = J₀² + J₁² =
/// (2/(π x)) (1 + sin(2x − π/2)/(2x) + O(x⁻²)), so the envelope is off by up to 1/(π x²) at x and
/// at the matching point 200: 2/(π · 200²) = 1.6e-5 in probability. (sinc²'s first-order
/// oscillations cancel; the same bound holds.)
const TAIL_OSCILLATION: f64 = 2.0 / (std::f64::consts::PI * 200.0 * 200.0);

/// The Kolmogorov–Smirnov distance between the empirical CDF of `xs` and `cdf`.
fn ks_distance(mut xs: Vec<f64>, cdf: impl Fn(f64) -> f64) -> f64 {
    xs.sort_by(f64::total_cmp);
    let n = xs.len() as f64;
    xs.iter()
        .enumerate()
        .map(|(i, &x)| {
            let c = cdf(x);
            (c - i as f64 / n).abs().max(((i + 1) as f64 / n - c).abs())
        })
        .fold(0.0, f64::max)
}

/// xorshift64* uniforms in (0, 1): an independent stream.
fn uniforms(n: usize, mut h: u64) -> Vec<f64> {
    (0..n)
        .map(|_| {
            h ^= h >> 12;
            h ^= h << 25;
            h ^= h >> 27;
            ((h.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        })
        .collect()
}

#[test]
fn the_sine_integral_meets_its_known_values() {
    // Si(π) = 1.851937052, Si(2π) = 1.418151576 (A&S table 5.1), Si(∞) = π/2
    assert!((si(std::f64::consts::PI) - 1.851_937_052).abs() < 1e-8);
    assert!((si(std::f64::consts::TAU) - 1.418_151_576).abs() < 1e-8);
    // both branches meet at 24
    assert!((si(24.0 - 1e-9) - si(24.0)).abs() < 1e-7);
    assert!((si(1e6) - FRAC_PI_2).abs() < 1e-6);
}

/// N uniform random draws of `random_draw`: the KS distance to the closed form `cdf` below the
/// 1 % critical value 1.63 / √N; N stratified draws `strat_draw(u)`, u = (i + ½)/N: below
/// 1/(2N) + [`TAIL_OSCILLATION`] + 1e-6, i.e. apart from the tail's averaged oscillation the
/// tables' whole error against the closed form is under 1e-6 in probability.
fn assert_draws_follow(
    seed: u64,
    random_draw: impl Fn(f64) -> f64,
    strat_draw: impl Fn(f64) -> f64,
    cdf: fn(f64) -> f64,
) {
    let n = 400_000;
    let random: Vec<f64> = uniforms(n, seed).iter().map(|&u| random_draw(u)).collect();
    let d = ks_distance(random, cdf);
    assert!(d < 1.63 / (n as f64).sqrt(), "random KS {d}");
    let n = 1 << 20;
    let strat: Vec<f64> = (0..n)
        .map(|i| strat_draw((i as f64 + 0.5) / n as f64))
        .collect();
    let d = ks_distance(strat, cdf);
    assert!(
        d < 0.5 / n as f64 + TAIL_OSCILLATION + 1e-6,
        "stratified KS {d}"
    );
}

#[test]
fn airy_draws_follow_rayleighs_encircled_energy() {
    assert_draws_follow(0x5eed, airy::sample_x, airy::sample_x, airy_cdf);
}

/// The same for one axis of the square aperture's sinc² (|x| drawn, against F(|x|)); the
/// stratified |x| drawn from w = |2u − 1| directly.
#[test]
fn sinc_draws_follow_the_square_apertures_enclosed_energy() {
    assert_draws_follow(
        0xfeed,
        |u| sinc::sample_x(u).abs(),
        |w| sinc::quantiles().sample(w),
        sinc_cdf,
    );
}

/// Draw by draw against the exact inverse of the tabulated CDF: within [`TOL_STEPS`] node
/// spacings (plus f32 rounding of the knots) and its CDF within 2⁻²⁰ of u, except in cells halved
/// [`MAX_SPLIT`] times (the dark rings' centres), where only the CDF bound holds. Also
/// bounds the table's size (it must stay in the L2 cache).
#[test]
fn quantile_draws_stay_within_table_resolution_of_the_exact_inverse() {
    let finest = 1.0 / (TOP as f64 * f64::from(1u32 << MAX_SPLIT));
    for (name, exact, q) in [
        ("airy", airy::table(), airy::quantiles()),
        ("sinc", sinc::table(), sinc::quantiles()),
    ] {
        let tol = TOL_STEPS * exact.step() + 2e-5;
        let mut floor_hits = 0;
        for u in uniforms(300_000, 99)
            .into_iter()
            .chain((0..200_000).map(|i| (f64::from(i) + 0.5) / 200_000.0))
        {
            let (want, got) = (exact.sample(u), q.sample(u));
            let j = ((u * TOP as f64) as usize).min(q.cells() - 1);
            let c = exact.cdf_at(got);
            assert!((c - u).abs() <= finest + 1e-7, "{name}: u {u}: CDF {c}");
            if q.halvings(j) == MAX_SPLIT && u < exact.nodes()[exact.nodes().len() - 1] {
                floor_hits += 1;
            } else {
                assert!(
                    (got - want).abs() <= tol + 1e-7 * want,
                    "{name}: u {u}: {got} vs {want}"
                );
            }
        }
        let kb = q.knot_count() * 4 / 1024;
        println!(
            "{name}: {} top cells, {} knots ({kb} KB), {floor_hits} of 500000 draws in finest cells",
            q.cells(),
            q.knot_count()
        );
        assert!(kb < 320, "{name}: {kb} KB of knots");
        // the dark rings' finest cells take a small share of the draws
        assert!(
            floor_hits < 500_000 / 20,
            "{name}: {floor_hits} draws at the finest cells"
        );
    }
}
