//! The Fraunhofer pattern of a circular aperture (the Airy pattern) and exact sampling of it.
//!
//! An aperture of radius `a` lit by a plane wave of wavenumber k = 2π n / λ₀ sends its light into
//! direction-cosine offsets ρ = |(Δα, Δβ)| with intensity (2 J₁(x) / x)², x = k a ρ. The fraction
//! inside x (the encircled energy, Lord Rayleigh's closed form) is
//!
//! ```text
//! L(x) = 1 − J₀(x)² − J₁(x)²,     dL/dx = 2 J₁(x)² / x
//! ```
//!
//! Behind an ideal lens of working f-number N this is the Airy disc: first zero at x = 3.8317
//! (r = 1.2197 λ N), 83.8 % of the energy inside it, L → 1 − 2/(π x) for large x. The sampler
//! tabulates L on x ∈ [0, 200] in steps of 0.01 (J₀, J₁ from `puruspe`) and inverts it exactly
//! ([`super::table::InverseCdf`], drawn through its direct quantile table
//! [`super::quantile::QuantileTable`]); beyond 200 (0.32 % of the energy) the asymptotic 1/x tail.
use std::sync::OnceLock;

use super::quantile::QuantileTable;
use super::table::InverseCdf;

/// First zero of J₁: the Airy pattern's first dark ring is at x = this (r = 1.2197 λ N).
pub const FIRST_ZERO_X: f64 = 3.831_705_970_207_512;

/// Grid step of the table in x.
const STEP: f64 = 0.01;
/// Last node of the table.
const X_MAX: f64 = 200.0;

/// Encircled energy of the Airy pattern inside x = k a ρ: 1 − J₀² − J₁².
pub fn encircled_energy(x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let (j0, j1) = (puruspe::Jn(0, x), puruspe::Jn(1, x));
    (1.0 - j0 * j0 - j1 * j1).clamp(0.0, 1.0)
}

/// Normalised intensity (2 J₁(x) / x)² (1 at x = 0).
pub fn intensity(x: f64) -> f64 {
    if x.abs() < 1e-8 {
        return 1.0;
    }
    let j = 2.0 * puruspe::Jn(1, x) / x;
    j * j
}

/// The x at which the encircled energy reaches `fraction` (bisection on the closed form).
pub fn x_at_energy(fraction: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    while encircled_energy(hi) < fraction {
        hi *= 2.0;
    }
    // L is non-decreasing: the first crossing is found by bisection after a coarse scan.
    let mut x = 0.0;
    while x < hi {
        if encircled_energy(x + 0.05) >= fraction {
            (lo, hi) = (x, x + 0.05);
            break;
        }
        x += 0.05;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if encircled_energy(mid) < fraction {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The tabulated inverse CDF of x (built once).
pub fn table() -> &'static InverseCdf {
    static TABLE: OnceLock<InverseCdf> = OnceLock::new();
    TABLE.get_or_init(|| {
        let n = (X_MAX / STEP).round() as usize + 1;
        let mut cdf: Vec<f64> = (0..n).map(|i| encircled_energy(i as f64 * STEP)).collect();
        // Rounding in J₀² + J₁² must not make the table decrease.
        for i in 1..n {
            cdf[i] = cdf[i].max(cdf[i - 1]);
        }
        InverseCdf::new(STEP, cdf)
    })
}

/// The quantile table of [`table`]'s exact inverse, which the draws use (built once).
pub fn quantiles() -> &'static QuantileTable {
    static QUANTILES: OnceLock<QuantileTable> = OnceLock::new();
    QUANTILES.get_or_init(|| QuantileTable::new(table()))
}

/// A draw of x = k a ρ from the Airy pattern for `u` ∈ [0, 1) ([`quantiles`]).
#[inline]
pub fn sample_x(u: f64) -> f64 {
    quantiles().sample(u)
}
