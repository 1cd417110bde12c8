//! The diffraction samplers' tables against plain references: the guided inverse-CDF search
//! against a binary search of the same table (bit for bit), the block form against the per-draw
//! one, and the azimuth table against libm.
use std::f64::consts::TAU;

use plenosim::optics::diffraction::table::{InverseCdf, BODY};
use plenosim::optics::diffraction::{airy, azimuth, sinc};

/// The exact inverse of `t`'s piecewise-linear CDF by binary search (the definition).
fn reference(t: &InverseCdf, u: f64) -> f64 {
    let c = t.nodes();
    let last = c.len() - 1;
    if u >= c[last] {
        return t.x_max() * (1.0 - c[last]) / (1.0 - u).max(f64::MIN_POSITIVE);
    }
    let i = c.partition_point(|&x| x <= u) - 1;
    let f = if c[i + 1] > c[i] {
        (u - c[i]) / (c[i + 1] - c[i])
    } else {
        0.0
    };
    (i as f64 + f) * t.step()
}

/// Uniform u, random u, u around the guide's seam and the table's end, and every node's value.
fn probes(t: &InverseCdf) -> Vec<f64> {
    let c = t.nodes();
    let c_max = c[c.len() - 1];
    let mut h = 11u64;
    (0..200_000u32)
        .map(|i| (f64::from(i) + 0.5) / 200_000.0)
        .chain((0..50_000).map(|_| {
            // xorshift64
            h ^= h << 13;
            h ^= h >> 7;
            h ^= h << 17;
            (h >> 11) as f64 / (1u64 << 53) as f64
        }))
        .chain(
            [BODY, c_max]
                .iter()
                .flat_map(|&s| (-50i32..50).map(move |k| s + f64::from(k) * f64::EPSILON)),
        )
        .chain(c.iter().copied())
        .filter(|u| (0.0..1.0).contains(u))
        .collect()
}

#[test]
fn guided_search_is_the_exact_inverse() {
    for t in [airy::table(), sinc::table()] {
        let us = probes(t);
        let mut block = vec![0.0; us.len()];
        t.sample_into(&us, &mut block);
        for (&u, &b) in us.iter().zip(&block) {
            let want = reference(t, u).to_bits();
            assert_eq!(t.sample(u).to_bits(), want, "u {u}");
            assert_eq!(b.to_bits(), want, "block, u {u}");
        }
    }
}

#[test]
fn signed_sinc_block_matches_per_draw() {
    let us: Vec<f64> = (0..10_000)
        .map(|i| (f64::from(i) + 0.25) / 10_000.0)
        .collect();
    let mut xs = vec![0.0; us.len()];
    sinc::sample_x_into(&us, &mut xs);
    for (&u, &x) in us.iter().zip(&xs) {
        assert_eq!(x.to_bits(), sinc::sample_x(u).to_bits(), "u {u}");
    }
}

/// Against libm's sin_cos over [0, 1) and at the table's nodes: within 1e-15 (libm's own argument
/// 2πt is rounded by up to 4.4e-16); unit length within 1e-15.
#[test]
fn azimuth_table_matches_libm() {
    let mut worst = 0.0f64;
    let nodes = (0..azimuth::STEPS).map(|k| k as f64 / azimuth::STEPS as f64);
    for t in (0..200_000u32)
        .map(|i| (f64::from(i) + 0.37) / 200_000.0)
        .chain(nodes)
    {
        let (c, s) = azimuth::cos_sin_turns(t);
        let (ws, wc) = (TAU * t).sin_cos();
        worst = worst.max((c - wc).abs()).max((s - ws).abs());
        assert!((c * c + s * s - 1.0).abs() < 1e-15, "t {t}");
    }
    assert!(worst < 1e-15, "worst {worst:e}");
}
