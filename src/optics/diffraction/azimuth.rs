//! The unit vector (cos 2πt, sin 2πt) of an azimuth given in turns t ∈ [0, 1), from a table of
//! [`STEPS`] exact unit vectors and a short series for the remainder: the diffraction samplers'
//! azimuth without a libm `sin_cos` per sample (see `PERFORMANCE.md`, "Diffraction").
//!
//! t = (k + f) / STEPS with k = ⌊t · STEPS⌋ (exact: STEPS is a power of two), φ = 2π f / STEPS
//! < 0.0246; (cos φ, sin φ) by their Taylor series to φ⁸ and φ⁹ (truncation below 1e-20), then
//! the table's vector of k rotated by φ. Accurate to a few ulps, so the sampled azimuth is uniform
//! to the precision of f64 like the libm form.
use std::f64::consts::TAU;
use std::sync::OnceLock;

/// Table entries (a power of two).
pub const STEPS: usize = 256;

/// The table of (cos, sin) at k / STEPS turns (built once).
pub fn table() -> &'static [(f64, f64); STEPS] {
    static TABLE: OnceLock<[(f64, f64); STEPS]> = OnceLock::new();
    TABLE.get_or_init(|| {
        std::array::from_fn(|k| {
            let (s, c) = (TAU * k as f64 / STEPS as f64).sin_cos();
            (c, s)
        })
    })
}

/// (cos 2πt, sin 2πt) for `t` ∈ [0, 1) (other t are taken modulo 1).
#[inline]
pub fn cos_sin_turns(t: f64) -> (f64, f64) {
    cos_sin_turns_in(table(), t)
}

/// [`cos_sin_turns`] with the [`table`] at hand (for lane loops).
#[inline(always)]
pub fn cos_sin_turns_in(table: &[(f64, f64); STEPS], t: f64) -> (f64, f64) {
    let scaled = t * STEPS as f64;
    // ⌊scaled⌋ without libm's `floor` (a call on the baseline x86-64 target): truncate, then step
    // down where truncation rounded up (negative non-integers)
    let trunc = scaled as i64;
    let k = (trunc - i64::from((trunc as f64) > scaled)) as f64;
    let phi = (scaled - k) * (TAU / STEPS as f64);
    let (c0, s0) = table[(k as i64).rem_euclid(STEPS as i64) as usize];
    let p2 = phi * phi;
    // cos φ = 1 − φ²/2! + φ⁴/4! − φ⁶/6! + φ⁸/8!, sin φ = φ (1 − φ²/3! + φ⁴/5! − φ⁶/7! + φ⁸/9!)
    let cos_phi =
        1.0 - p2 * (1.0 / 2.0 - p2 * (1.0 / 24.0 - p2 * (1.0 / 720.0 - p2 * (1.0 / 40320.0))));
    let sin_phi = phi
        * (1.0
            - p2 * (1.0 / 6.0 - p2 * (1.0 / 120.0 - p2 * (1.0 / 5040.0 - p2 * (1.0 / 362_880.0)))));
    (c0 * cos_phi - s0 * sin_phi, s0 * cos_phi + c0 * sin_phi)
}
