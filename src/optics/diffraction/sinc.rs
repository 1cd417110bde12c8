//! The Fraunhofer pattern of a square aperture: separable sinc² in each axis, and exact sampling.
//!
//! A square aperture of half-side `h` sends its light into direction-cosine offsets (Δα, Δβ) with
//! intensity sinc²(k h Δα) · sinc²(k h Δβ), sinc x = sin x / x, k = 2π n / λ₀. Each axis is an
//! independent draw of x = k h Δ from the density sin² x / (π x²) on ℝ. The fraction inside |x| < X
//! is F(X) = (2/π) (Si(2X) − sin² X / X): 90.28 % inside the first zero X = π, and
//! 1 − F → 1 / (π X) for large X. The table integrates the density numerically (Simpson, 20
//! sub-steps per node) on |x| ∈ [0, 200] in steps of 0.01 and inverts it exactly
//! ([`super::table::InverseCdf`], drawn through its direct quantile table
//! [`super::quantile::QuantileTable`]); beyond 200 (0.16 % of the energy) the asymptotic 1/x tail.
use std::sync::OnceLock;

use super::quantile::QuantileTable;
use super::table::InverseCdf;

const STEP: f64 = 0.01;
const X_MAX: f64 = 200.0;

/// Density of |x| on [0, ∞): (2/π) sin² x / x².
fn density(x: f64) -> f64 {
    let s = if x.abs() < 1e-8 { 1.0 } else { x.sin() / x };
    std::f64::consts::FRAC_2_PI * s * s
}

/// The tabulated inverse CDF of |x| (built once).
pub fn table() -> &'static InverseCdf {
    static TABLE: OnceLock<InverseCdf> = OnceLock::new();
    TABLE.get_or_init(|| {
        let n = (X_MAX / STEP).round() as usize + 1;
        const SUB: usize = 20;
        let h = STEP / SUB as f64;
        let mut cdf = Vec::with_capacity(n);
        let mut acc = 0.0;
        cdf.push(0.0);
        for i in 1..n {
            let x0 = (i - 1) as f64 * STEP;
            let mut s = density(x0) + density(x0 + STEP);
            for k in 1..SUB {
                s += density(x0 + k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
            }
            acc += s * h / 3.0;
            cdf.push(acc.min(1.0));
        }
        InverseCdf::new(STEP, cdf)
    })
}

/// The quantile table of [`table`]'s exact inverse, which the draws use (built once).
pub fn quantiles() -> &'static QuantileTable {
    static QUANTILES: OnceLock<QuantileTable> = OnceLock::new();
    QUANTILES.get_or_init(|| QuantileTable::new(table()))
}

/// Encircled (here: enclosed, one axis) energy F(X) of the tabulated pattern within |x| < X.
pub fn enclosed_energy(x: f64) -> f64 {
    table().cdf_at(x.abs())
}

/// A signed draw of x = k h Δ for `u` ∈ [0, 1): the sign from u < ½, |x| from 2 |u − ½|.
#[inline]
pub fn sample_x(u: f64) -> f64 {
    sample_x_in(quantiles(), u)
}

/// [`sample_x`] with the [`quantiles`] at hand (for lane loops).
#[inline(always)]
pub fn sample_x_in(q: &QuantileTable, u: f64) -> f64 {
    let w = (2.0 * u - 1.0).abs();
    let x = q.sample(w.min(1.0 - f64::EPSILON));
    if u < 0.5 {
        -x
    } else {
        x
    }
}

/// [`sample_x`] for every entry of `u`, into `x` (same values) in one lane loop.
pub fn sample_x_into(u: &[f64], x: &mut [f64]) {
    let q = quantiles();
    for (x, &u) in x.iter_mut().zip(u) {
        *x = sample_x_in(q, u);
    }
}
