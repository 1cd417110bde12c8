//! Diffraction at apertures for the ray tracer: the Fraunhofer pattern of the aperture sampled
//! exactly (`airy`) or Heisenberg-uncertainty ray bending (`hurb`), applied where a ray crosses the
//! main lens's aperture stop and the microlens aperture in front of its pixel.
//!
//! # Conventions
//! - An aperture lies in a plane z = const of the lens frame (the MLA's local frame for a tilted
//!   array); a ray's point on it is given relative to the aperture's centre, mm.
//! - A deflection changes the ray's transverse direction cosines (α, β) = (d_x, d_y) and keeps the
//!   sign of d_z (Fraunhofer diffraction is a shift of the angular spectrum in direction-cosine
//!   space, exact for tilted rays). A deflection past |(α, β)| = 1 is evanescent: the ray is lost.
//! - Wavenumber k = 2π n / λ₀ (λ₀ the vacuum wavelength, n the medium's index right after the
//!   aperture). With the Lagrange invariant this makes the stop's pattern, imaged into the exit
//!   pupil, the lens's image-side Airy pattern of working f-number N: first zero 1.22 λ₀ N.
//! - Backward tracing (sensor → scene) applies the same kernel: it is symmetric, so by reciprocity
//!   the reversed ray sees what the forward light would.
//!
//! Modules: [`table`] (exact inverse-CDF sampling), [`quantile`] (its inverse tabulated directly:
//! the samplers' draws), [`azimuth`] (cos, sin of a uniform azimuth
//! from a table), [`airy`] (circular aperture: (2 J₁(x)/x)²),
//! [`sinc`] (square aperture, e.g. a rectangular array's microlens: sinc² per axis), [`hurb`].
pub mod airy;
pub mod azimuth;
pub mod hurb;
pub mod quantile;
pub mod sinc;
pub mod table;

use crate::optics::batch::BLOCK;

use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};

/// HURB's default scale γ = √2 (Lin 2015; ISET3D's pbrt-v4, optrace).
pub const DEFAULT_HURB_GAMMA: f64 = std::f64::consts::SQRT_2;

/// How rays are diffracted at apertures.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DiffractionMode {
    /// Geometric optics (renders are byte-identical to those made before diffraction existed).
    #[default]
    Off,
    /// The aperture's Fraunhofer pattern: (2 J₁(x)/x)² for a disc, sinc² × sinc² for a square.
    Airy,
    /// Heisenberg-uncertainty ray bending ([`hurb`]).
    Hurb,
}

impl DiffractionMode {
    /// `off`, `airy`, `hurb`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Off => "off",
            Self::Airy => "airy",
            Self::Hurb => "hurb",
        }
    }
}

/// Where rays are diffracted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct DiffractionSites {
    /// At the main lens's aperture stop.
    pub stop: bool,
    /// At the microlens aperture in front of the pixel (plenoptic cameras).
    pub mla: bool,
}

impl Default for DiffractionSites {
    fn default() -> Self {
        Self {
            stop: true,
            mla: true,
        }
    }
}

impl DiffractionSites {
    /// Parses `stop`, `mla` or `stop,mla`.
    pub fn parse(text: &str) -> Result<Self, String> {
        let mut sites = Self {
            stop: false,
            mla: false,
        };
        for part in text.split(',').map(str::trim) {
            match part {
                "stop" => sites.stop = true,
                "mla" => sites.mla = true,
                other => {
                    return Err(format!(
                        "diffraction site {other:?}: expected `stop`, `mla` or `stop,mla`"
                    ))
                }
            }
        }
        Ok(sites)
    }
}

/// The diffraction settings of a render or PSF.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DiffractionSettings {
    /// The mode.
    pub mode: DiffractionMode,
    /// Where it applies.
    pub sites: DiffractionSites,
    /// HURB's γ.
    pub hurb_gamma: f64,
    /// Vacuum wavelength of the diffraction in a monochrome render, nm; `None`: the lens file's
    /// index line. Without dispersion the glasses keep their index-line indices (as in every
    /// non-dispersive render): this changes only the diffraction angles. With dispersion each
    /// channel is traced and diffracted at its own line and this is ignored.
    pub wavelength_nm: Option<f64>,
}

impl Default for DiffractionSettings {
    fn default() -> Self {
        Self {
            mode: DiffractionMode::Off,
            sites: DiffractionSites::default(),
            hurb_gamma: DEFAULT_HURB_GAMMA,
            wavelength_nm: None,
        }
    }
}

impl DiffractionSettings {
    /// Whether the stop diffracts.
    pub fn at_stop(&self) -> bool {
        self.mode != DiffractionMode::Off && self.sites.stop
    }
    /// Whether the microlenses diffract.
    pub fn at_mla(&self) -> bool {
        self.mode != DiffractionMode::Off && self.sites.mla
    }
    /// Checks the numbers (γ > 0 and finite, 200 nm ≤ λ ≤ 2000 nm).
    pub fn validate(&self) -> Result<(), String> {
        if !(self.hurb_gamma.is_finite() && self.hurb_gamma > 0.0) {
            return Err(format!(
                "hurb gamma must be a finite number > 0, got {}",
                self.hurb_gamma
            ));
        }
        if let Some(l) = self.wavelength_nm {
            if !(200.0..=2000.0).contains(&l) {
                return Err(format!(
                    "wavelength must be between 200 and 2000 nm, got {l}"
                ));
            }
        }
        Ok(())
    }
}

/// An aperture, centred on the ray's reference point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Aperture {
    /// A disc (the aperture stop; a hexagonal array's microlens).
    Disc {
        /// Radius, mm.
        radius_mm: f64,
    },
    /// A square (a rectangular array's microlens), sides along its own axes.
    Square {
        /// Half the side, mm.
        half_side_mm: f64,
        /// (sin, cos) of the angle from the frame's x axis to the square's first side.
        rot: (f64, f64),
    },
}

/// A diffraction mode at one wavelength and medium: turns a ray crossing an aperture into its
/// diffracted direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Diffractor {
    /// Airy or HURB (never off).
    pub mode: DiffractionMode,
    /// Wavenumber 2π n / λ₀, 1/mm.
    pub k_per_mm: f64,
    /// HURB's γ.
    pub gamma: f64,
}

impl Diffractor {
    /// The diffractor of `mode` (`None` for off) at vacuum wavelength `wavelength_nm` in a medium
    /// of index `n`.
    pub fn new(mode: DiffractionMode, wavelength_nm: f64, n: f64, gamma: f64) -> Option<Self> {
        (mode != DiffractionMode::Off).then(|| Self {
            mode,
            k_per_mm: std::f64::consts::TAU * n / (wavelength_nm * 1e-6),
            gamma,
        })
    }

    /// The shift of the transverse direction cosines that `airy` draws from `u` for `aperture`
    /// (it depends on neither the ray's point nor its direction); `None` for other modes.
    #[inline]
    pub fn airy_kick(&self, aperture: Aperture, u: DVec2) -> Option<DVec2> {
        if self.mode != DiffractionMode::Airy {
            return None;
        }
        Some(match aperture {
            Aperture::Disc { radius_mm } => {
                let rho = airy::sample_x(u.x) / (self.k_per_mm * radius_mm);
                let (c, s) = azimuth::cos_sin_turns(u.y);
                DVec2::new(rho * c, rho * s)
            }
            Aperture::Square { half_side_mm, rot } => {
                let scale = 1.0 / (self.k_per_mm * half_side_mm);
                rotate(
                    DVec2::new(sinc::sample_x(u.x), sinc::sample_x(u.y)) * scale,
                    rot,
                )
            }
        })
    }

    /// [`airy_kick`](Self::airy_kick) of a square aperture of half side `half_side_mm` rotated by
    /// `rot` for every lane, lane l drawing `(u[0][l], u[1][l])`, into `kick` (same values, in one
    /// lane loop). The mode must be Airy.
    pub fn airy_square_kicks(
        &self,
        half_side_mm: f64,
        rot: (f64, f64),
        u: &[[f64; BLOCK]; 2],
        kick: &mut [[f64; BLOCK]; 2],
    ) {
        debug_assert_eq!(self.mode, DiffractionMode::Airy);
        let scale = 1.0 / (self.k_per_mm * half_side_mm);
        let q = sinc::quantiles();
        for l in 0..BLOCK {
            let x = DVec2::new(sinc::sample_x_in(q, u[0][l]), sinc::sample_x_in(q, u[1][l]));
            let k = rotate(x * scale, rot);
            (kick[0][l], kick[1][l]) = (k.x, k.y);
        }
    }

    /// The diffracted unit direction of a ray with unit direction `d` crossing `aperture` at
    /// `local_mm` from its centre (same frame as `d`), from two uniform numbers `u` ∈ [0, 1)².
    /// `None`: the deflection is evanescent (the ray carries no light on).
    #[inline]
    pub fn deflect(
        &self,
        aperture: Aperture,
        local_mm: DVec2,
        d: DVec3,
        u: DVec2,
    ) -> Option<DVec3> {
        match (self.mode, aperture) {
            (DiffractionMode::Off, _) => Some(d),
            (DiffractionMode::Airy, _) => apply_kick(d, self.airy_kick(aperture, u)?),
            (DiffractionMode::Hurb, Aperture::Disc { radius_mm }) => {
                let r = local_mm.length();
                let radial = if r > 0.0 { local_mm / r } else { DVec2::X };
                let delta_b = (radius_mm - r).max(0.0);
                let delta_a = (delta_b * radius_mm).sqrt();
                let b = DVec3::new(radial.x, radial.y, 0.0);
                let a = DVec3::new(radial.y, -radial.x, 0.0);
                let n = hurb::box_muller(u);
                let out = hurb::bend(
                    d,
                    (b, a),
                    DVec2::new(delta_b, delta_a),
                    self.k_per_mm,
                    self.gamma,
                    n,
                );
                Some(out)
            }
            (DiffractionMode::Hurb, Aperture::Square { half_side_mm, rot }) => {
                let p = rotate(local_mm, (-rot.0, rot.1));
                let delta =
                    DVec2::new(half_side_mm - p.x.abs(), half_side_mm - p.y.abs()).max(DVec2::ZERO);
                let bx = rotate(DVec2::X, rot);
                let b = DVec3::new(bx.x, bx.y, 0.0);
                let a = DVec3::new(-bx.y, bx.x, 0.0);
                let n = hurb::box_muller(u);
                Some(hurb::bend(d, (b, a), delta, self.k_per_mm, self.gamma, n))
            }
        }
    }
}

/// `v` rotated by the angle whose (sin, cos) is `rot`.
#[inline]
fn rotate(v: DVec2, (s, c): (f64, f64)) -> DVec2 {
    DVec2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

/// Unit direction `d` with its transverse direction cosines shifted by `kick`, z sign kept;
/// `None` past grazing.
#[inline]
pub fn apply_kick(d: DVec3, kick: DVec2) -> Option<DVec3> {
    let (a, b) = (d.x + kick.x, d.y + kick.y);
    let t = 1.0 - a * a - b * b;
    if t <= 0.0 {
        return None;
    }
    Some(DVec3::new(a, b, t.sqrt().copysign(d.z)))
}
