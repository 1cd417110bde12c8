//! Heisenberg-uncertainty ray bending (HURB; Heinisch & Chou 1971, Freniere, Gregory & Hassler
//! 1999): a statistical stand-in for edge diffraction that bends each ray by a random angle whose
//! spread grows as the ray passes closer to the aperture's edge.
//!
//! For a ray crossing the aperture at distance Δ from the edge along an axis, the position
//! uncertainty Δ and Δp ≥ ħ / (2Δ) give tan σ = γ / (2 k Δ), k = 2π n / λ₀; the tangent of the
//! bending angle along that axis is normal with standard deviation tan σ (Coffey 1998; Serikov
//! 2001). The two axes are those of the largest ellipse about the ray's point inside the aperture
//! (optrace's construction):
//! - disc of radius R, ray at radius r: radial Δ_b = R − r, tangential Δ_a = √(Δ_b R) (the ellipse
//!   whose end curvature matches the rim);
//! - square of half-side h: Δ_b = h − |x|, Δ_a = h − |y| along its sides.
//!
//! A tilted ray sees the axes foreshortened: the bending axes become b′ = s × a′ and
//! a′ = b × s (normalised) and each Δ is multiplied by cos ψ = √(1 − (s·axis)²); the new direction
//! is s + b′ tan θ_b + a′ tan θ_a, normalised.
//!
//! γ (`--hurb-gamma`) defaults to √2 ([`super::DEFAULT_HURB_GAMMA`]): Lin (2015, p. 17) fitted it to
//! the diffraction pattern of a circular aperture; ISET3D's pbrt-v4 and optrace use it too (γ = 1
//! in Freniere's paper). HURB has no phase: it reproduces the Airy pattern's envelope and encircled
//! energy, not its dark rings (see the README's Diffraction section for the measured accuracy).
use glam::{DVec2, DVec3};

/// The new unit direction of a ray with unit direction `s` that crosses an aperture whose local
/// edge distances are `delta_mm = (Δ_b, Δ_a)` along the in-plane unit axes `b`, `a`, with
/// wavenumber `k_per_mm` and scale `gamma`; `normal` = two standard normal draws.
#[inline]
pub fn bend(
    s: DVec3,
    (b, a): (DVec3, DVec3),
    delta_mm: DVec2,
    k_per_mm: f64,
    gamma: f64,
    normal: DVec2,
) -> DVec3 {
    let a1 = b.cross(s).normalize_or_zero();
    let b1 = s.cross(a1).normalize_or_zero();
    let cos_b = (1.0 - s.dot(b).powi(2)).max(0.0).sqrt();
    let cos_a = (1.0 - s.dot(a).powi(2)).max(0.0).sqrt();
    let tiny = 1e-12;
    let tan_sigma_b = gamma / (2.0 * k_per_mm * (delta_mm.x * cos_b).max(tiny));
    let tan_sigma_a = gamma / (2.0 * k_per_mm * (delta_mm.y * cos_a).max(tiny));
    (s + b1 * (normal.x * tan_sigma_b) + a1 * (normal.y * tan_sigma_a)).normalize()
}

/// Two independent standard normal draws from `u` ∈ [0, 1)² (Box–Muller).
#[inline]
pub fn box_muller(u: DVec2) -> DVec2 {
    let r = (-2.0 * (1.0 - u.x).max(f64::MIN_POSITIVE).ln()).sqrt();
    let (c, s) = super::azimuth::cos_sin_turns(u.y);
    DVec2::new(r * c, r * s)
}
