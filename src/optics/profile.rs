//! Surface shapes. Each profile is given in its *local* frame: origin at the surface vertex, +z along
//! the lens axis toward the image (so the lens frame shifted by the vertex position).
//!
//! Sag convention: a point of the surface at radial distance `r` from the axis lies at `z = sag(r)`.
//!
//! - [`Profile::Plane`]: `z = 0`.
//! - [`Profile::Sphere`]: `z = c r² / (1 + sqrt(1 − c² r²))`, `c = 1/R` (R > 0: centre at +z).
//! - [`Profile::EvenAsphere`]: `z = c r² / (1 + sqrt(1 − (1+k) c² r²)) + Σ_{j=2..10} A_{2j} r^{2j}`
//!   (conic constant `k`: k = 0 sphere, −1 < k < 0 prolate ellipse, k = −1 paraboloid, k < −1
//!   hyperboloid, k > 0 oblate ellipse; coefficients A4…A20, mm^(1−2j)).
//!
//! Intersections: plane and sphere analytically (cancellation-free quadratic roots, the root on the vertex
//! cap chosen as in pbrt); even aspheres by Newton iteration on
//! `f(t) = z(t) − sag(r(t))`, started at the base-sphere hit, with a tolerance and an iteration cap
//! (Spencer & Murty 1962; Welford, *Aberrations of Optical Systems*, §4).
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Newton iteration settings for aspheric intersections.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NewtonSettings {
    /// Stop when the parameter step |Δt| is below this (mm along the unit ray).
    pub tolerance_mm: f64,
    /// Give up (NoConvergence) after this many iterations.
    pub max_iterations: u32,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        Self {
            tolerance_mm: 1e-12,
            max_iterations: 40,
        }
    }
}

/// Coefficients A4, A6, …, A20 of an even asphere (index 0 is A4).
pub type AsphereCoefficients = [f64; 9];

/// Shape of an optical surface.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Profile {
    /// Flat surface perpendicular to the axis.
    Plane,
    /// Sphere of radius R (never infinite: a flat is [`Profile::Plane`]); both R (as written in the
    /// prescription, kept exactly) and c = 1/R (used by the tracer) are stored. Build with
    /// [`Profile::sphere`].
    Sphere {
        /// Radius R in mm; positive when the centre of curvature lies at +z.
        radius_mm: f64,
        /// Curvature 1/R in 1/mm (= 1/radius_mm).
        curvature_per_mm: f64,
    },
    /// Even asphere: conic base of radius R plus A4…A20 polynomial terms.
    EvenAsphere {
        /// Base radius R in mm (centre of curvature at +z when positive).
        radius_mm: f64,
        /// Conic constant k.
        conic: f64,
        /// A4, A6, …, A20.
        coefficients: AsphereCoefficients,
    },
}

/// Why an intersection failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IntersectError {
    /// The line does not meet the surface (or meets it outside its defined domain).
    Missed,
    /// Newton iteration did not converge within the cap.
    NoConvergence,
}

impl Profile {
    /// A sphere of radius `radius_mm` (positive: centre at +z).
    pub fn sphere(radius_mm: f64) -> Self {
        Profile::Sphere {
            radius_mm,
            curvature_per_mm: 1.0 / radius_mm,
        }
    }

    /// Vertex curvature 1/R (0 for a plane); the paraxial trace uses only this.
    #[inline]
    pub fn curvature_per_mm(&self) -> f64 {
        match *self {
            Profile::Plane => 0.0,
            Profile::Sphere {
                curvature_per_mm, ..
            } => curvature_per_mm,
            Profile::EvenAsphere { radius_mm, .. } => 1.0 / radius_mm,
        }
    }

    /// Vertex radius R in mm (`None` for a plane).
    pub fn radius_mm(&self) -> Option<f64> {
        match *self {
            Profile::Plane => None,
            Profile::Sphere { radius_mm, .. } => Some(radius_mm),
            Profile::EvenAsphere { radius_mm, .. } => Some(radius_mm),
        }
    }

    /// Largest radial distance (mm) at which the sag is defined (∞ for planes, |R| for spheres,
    /// `1/(|c| sqrt(1+k))` for conics with 1+k > 0).
    pub fn max_radius_mm(&self) -> f64 {
        match *self {
            Profile::Plane => f64::INFINITY,
            Profile::Sphere { radius_mm, .. } => radius_mm.abs(),
            Profile::EvenAsphere {
                radius_mm, conic, ..
            } => {
                let kk = 1.0 + conic;
                if kk <= 0.0 {
                    f64::INFINITY
                } else {
                    radius_mm.abs() / kk.sqrt()
                }
            }
        }
    }

    /// Sag and its derivative with respect to ρ = r², or `None` outside the domain.
    #[inline]
    pub fn sag_and_slope_rho(&self, rho: f64) -> Option<(f64, f64)> {
        match *self {
            Profile::Plane => Some((0.0, 0.0)),
            Profile::Sphere {
                curvature_per_mm: c,
                ..
            } => {
                let q2 = 1.0 - c * c * rho;
                if q2 < 0.0 {
                    return None;
                }
                let q = q2.sqrt();
                Some((c * rho / (1.0 + q), 0.5 * c / q))
            }
            Profile::EvenAsphere {
                radius_mm,
                conic,
                ref coefficients,
            } => {
                let c = 1.0 / radius_mm;
                let q2 = 1.0 - (1.0 + conic) * c * c * rho;
                if q2 < 0.0 {
                    return None;
                }
                let q = q2.sqrt();
                let mut z = c * rho / (1.0 + q);
                let mut dz = if q > 0.0 { 0.5 * c / q } else { f64::INFINITY };
                // Horner in ρ: Σ A_{2j} ρ^j, j = 2..10, and its derivative Σ j A_{2j} ρ^{j-1}.
                let mut p = 0.0;
                let mut dp = 0.0;
                for (idx, &a) in coefficients.iter().enumerate().rev() {
                    let j = (idx + 2) as f64;
                    p = p * rho + a;
                    dp = dp * rho + j * a;
                }
                // p currently = Σ A_{2j} ρ^{j-2}; dp = Σ j A_{2j} ρ^{j-2}.
                z += p * rho * rho;
                dz += dp * rho;
                Some((z, dz))
            }
        }
    }

    /// Sag z(r) in mm at radial distance `r_mm`, or `None` where the surface is undefined.
    pub fn sag(&self, r_mm: f64) -> Option<f64> {
        self.sag_and_slope_rho(r_mm * r_mm).map(|(z, _)| z)
    }

    /// Unit surface normal at the local point `(x, y, sag)`, oriented with +z component
    /// (`(−∂z/∂x, −∂z/∂y, 1)` normalised), or `None` outside the domain.
    pub fn normal(&self, x_mm: f64, y_mm: f64) -> Option<DVec3> {
        let (_, s) = self.sag_and_slope_rho(x_mm * x_mm + y_mm * y_mm)?;
        let n = DVec3::new(-2.0 * x_mm * s, -2.0 * y_mm * s, 1.0);
        let l = n.length();
        if l.is_finite() {
            Some(n / l)
        } else {
            None
        }
    }

    /// Intersects the line `p + t d` (local frame, `d` unit) with the surface. Returns the parameter
    /// `t` (may be negative: sequential tracing allows virtual segments) and the unit normal at the hit
    /// (+z oriented).
    #[inline]
    pub fn intersect(
        &self,
        p: DVec3,
        d: DVec3,
        newton: NewtonSettings,
    ) -> Result<(f64, DVec3), IntersectError> {
        match *self {
            Profile::Plane => {
                if d.z == 0.0 {
                    return Err(IntersectError::Missed);
                }
                Ok((-p.z / d.z, DVec3::Z))
            }
            Profile::Sphere {
                curvature_per_mm: c,
                ..
            } => {
                let t = sphere_t(c, p, d).ok_or(IntersectError::Missed)?;
                let q = p + t * d;
                let n = DVec3::new(-c * q.x, -c * q.y, 1.0 - c * q.z);
                // |n| = 1 on the sphere exactly; normalise anyway against rounding.
                Ok((t, n.normalize()))
            }
            Profile::EvenAsphere { radius_mm, .. } => {
                let c = 1.0 / radius_mm;
                let mut t = match sphere_t(c, p, d) {
                    Some(t) => t,
                    None if d.z != 0.0 => -p.z / d.z,
                    None => 0.0,
                };
                let mut converged = false;
                for _ in 0..newton.max_iterations {
                    let q = p + t * d;
                    let rho = q.x * q.x + q.y * q.y;
                    let Some((s, ds)) = self.sag_and_slope_rho(rho) else {
                        return Err(IntersectError::NoConvergence);
                    };
                    let f = q.z - s;
                    let df = d.z - 2.0 * ds * (q.x * d.x + q.y * d.y);
                    let step = f / df;
                    if !step.is_finite() {
                        return Err(IntersectError::NoConvergence);
                    }
                    t -= step;
                    if step.abs() <= newton.tolerance_mm {
                        converged = true;
                        break;
                    }
                }
                if !converged {
                    return Err(IntersectError::NoConvergence);
                }
                let q = p + t * d;
                let Some((_, ds)) = self.sag_and_slope_rho(q.x * q.x + q.y * q.y) else {
                    return Err(IntersectError::Missed);
                };
                let n = DVec3::new(-2.0 * q.x * ds, -2.0 * q.y * ds, 1.0);
                let l = n.length();
                if !l.is_finite() {
                    return Err(IntersectError::Missed);
                }
                Ok((t, n / l))
            }
        }
    }
}

/// Intersection parameter of the line `p + t d` (|d| = 1) with the sphere `c(x²+y²+z²) − 2z = 0`:
/// roots of `c t² + 2B t + E = 0`, computed without cancellation as `t_a = q/c`, `t_b = E/q` with
/// `q = −(B + sign(B)·sqrt(B² − cE))`. The root on the cap through the vertex is chosen as in pbrt's
/// `IntersectSphericalElement`: the nearer one when `(d_z > 0) XOR (c < 0)`, else the farther one
/// (for c → 0, `t_a` → ±∞ and the plane root `t_b` is selected).
#[inline]
fn sphere_t(c: f64, p: DVec3, d: DVec3) -> Option<f64> {
    let b = c * p.dot(d) - d.z;
    let e = c * p.length_squared() - 2.0 * p.z;
    let disc = b * b - c * e;
    if disc < 0.0 {
        return None;
    }
    let q = -(b + disc.sqrt().copysign(b));
    if q == 0.0 {
        return None;
    }
    let (ta, tb) = (q / c, e / q);
    let closer = (d.z > 0.0) ^ (c < 0.0);
    let t = if closer { ta.min(tb) } else { ta.max(tb) };
    t.is_finite().then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_sag_matches_circle() {
        // R = -50: centre at z = -50, the cap through the vertex is z = -50 + sqrt(2500 - r²).
        let p = Profile::sphere(-50.0);
        let r: f64 = 20.0;
        let expected = -50.0 + (2500.0 - r * r).sqrt();
        assert!((p.sag(r).unwrap() - expected).abs() < 1e-12);
    }
}
