//! Ray generation from the sensor: pixel sample → microlens (exact thick or thin) → main-lens rear.
//!
//! Rays are generated backwards (from the sensor toward the scene) in the lens frame. The estimator of
//! pixel irradiance samples a point on the pixel and a point on the exit aperture of the optics right in
//! front of it (the microlens's flat back face, or the rear element for a conventional camera), so each
//! generated ray carries the geometric weight `A · cos θ_sensor · cos θ_aperture / r²` (A: sampled area,
//! both planes ⟂ z). Radiance along the ray times this weight, averaged over samples, is the irradiance.
use glam::{DVec2, DVec3};

use super::config::{Camera, PlacedMla};
use super::mla::{Lattice, MicrolensModel};
use super::mla_lookup::{LaneCell, MlaLookup};
use crate::optics::batch::f64x::{sel, Block};
use crate::optics::batch::{ALIVE, BLOCK, MISSED, TIR};
use crate::optics::diffraction::{Aperture, DiffractionMode, Diffractor};
use crate::optics::trace::{refract, trace, Direction, Ray, TraceOutcome};

/// A camera ray that left the main lens toward the scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraRay {
    /// The ray after the first lens surface, lens frame.
    pub ray: Ray,
    /// Geometric weight of the sample (see module docs), mm².
    pub weight: f64,
}

/// Why a camera sample carries no light.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleLoss {
    /// The point lies outside every microlens aperture.
    MissedMla,
    /// Total internal reflection inside a microlens.
    MlaTir,
    /// Stopped in the main lens (vignetted, TIR, missed, no convergence).
    MainLens,
}

/// Precomputed per-camera quantities for ray generation (MIC magnification, lattice rotation,
/// microlens sphere). Build once per render with [`RayGenerator::new`].
#[derive(Debug, Clone, Copy)]
pub struct RayGenerator<'a> {
    camera: &'a Camera,
    /// 1 / the MIC magnification 1 + f_m / (d − X) ([`mic_magnification`]); 1 without an MLA.
    /// Both microlens paths multiply by it (a divide per sample costs more than the rest of
    /// the lattice lookup).
    inv_mic_k: f64,
    /// sin, cos of the lattice rotation.
    rot: (f64, f64),
    /// The array's tilt, `None` when it is parallel to the sensor.
    tilt: Option<TiltFrame>,
    /// Constants of the vectorised microlens step (untilted arrays: any lattice, 1 or 3 types).
    step: Option<LaneStep>,
    /// Where a thick microlens's back face is sampled ([`BackWindow`]).
    window: BackWindow,
}

/// The thick microlens's aperture is its curved front, where neighbouring lenslets meet (the flat
/// back is one continuous substrate). Backwards from a pixel at p the renderer samples the back
/// face, so it samples the front cell's *preimage* there: paraxially a ray from p through the
/// back-face point b crosses the front vertex plane at b·(1 + κ) − κ·p, κ = t / (n·(p_z − z_back)),
/// so the cell [c ± D/2] at the front is the back-face window centred at (c + κ·p)/(1 + κ) of side
/// D/(1 + κ). The window is that, widened on each side by `margin_mm` (a bound on Snell's and the
/// front sag's departure from the paraxial preimage); a sample whose front exit lies outside the
/// cell is rejected. (Sampling the cell itself on the back face, as before, shifted each view's
/// sampling window by −κ·k·s_px at the front and moved S by −κ·s_px/d_ML: −0.0063 px on the
/// paper's Sironar SPC, which made S_thin − S_thick come out with the wrong sign.)
#[derive(Debug, Clone, Copy, PartialEq)]
struct BackWindow {
    /// t / n, mm.
    t_over_n: f64,
    /// Widening of the paraxial preimage on each side, mm.
    margin_mm: f64,
}

impl BackWindow {
    fn new(camera: &Camera) -> Self {
        let Some(placed) = camera.mla else {
            return Self {
                t_over_n: 0.0,
                margin_mm: 0.0,
            };
        };
        let m = placed.mla;
        let t = m.thickness_mm;
        let d = m.diameter_mm;
        let k = mic_magnification(camera).unwrap_or(1.0);
        // Largest lateral run of a ray from a pixel to the back face of its microlens: the MIC's
        // offset from its lens centre at the lattice rim, plus the cell on the sensor and on the
        // back face (corners).
        let rim = m.bounding_radius_mm() + m.offset_mm[0].hypot(m.offset_mm[1]);
        let lateral = rim * (k - 1.0).abs() + (k + 1.0) * d * std::f64::consts::FRAC_1_SQRT_2;
        // A tilted array may come closer to the sensor by a tenth of the gap (see config.rs).
        let gap = 0.9 * (camera.sensor_z_mm - placed.back_z_mm);
        let tan_air = lateral / gap;
        let sin_air = tan_air / (1.0 + tan_air * tan_air).sqrt();
        let tan_glass = sin_air / (m.n * m.n - sin_air * sin_air).sqrt();
        // Snell against its paraxial form over the thickness, and the shortening of the glass path
        // by the front sag at the cell corner (the most curved lens type).
        let r = m.shortest_f_m_mm() * (m.n - 1.0);
        let corner = match m.lattice {
            Lattice::Rectangular => d * std::f64::consts::FRAC_1_SQRT_2,
            Lattice::Hexagonal => 0.5 * d,
        };
        let sag = r - (r * r - corner * corner).max(0.0).sqrt();
        let margin_mm = t * (tan_air / m.n - tan_glass).abs() + sag * tan_glass + 1e-4 * d;
        Self {
            t_over_n: t / m.n,
            margin_mm,
        }
    }

    /// (κ, 1/(1 + κ), side scale) for a pixel at `p_z` behind a back face at `back_z`: the
    /// sampled window's side is `scale` × D.
    #[inline(always)]
    fn kappa_scale(&self, p_z: f64, back_z: f64, diameter: f64) -> (f64, f64, f64) {
        let kappa = self.t_over_n / (p_z - back_z);
        let inv = 1.0 / (1.0 + kappa);
        (kappa, inv, inv + 2.0 * self.margin_mm / diameter)
    }
}

/// A tilted MLA's local frame: the lens frame rotated about `pivot` so that the array is
/// sensor-parallel in it. Lens-frame point P = pivot + R (P_local − pivot).
#[derive(Debug, Clone, Copy)]
struct TiltFrame {
    /// R (MLA-local → lens-frame directions).
    r: glam::DMat3,
    /// Rᵀ.
    r_t: glam::DMat3,
    /// Lattice centre on the front vertex plane, lens frame.
    pivot: DVec3,
    /// The sensor normal (+z of the lens frame) in local coordinates.
    sensor_normal: DVec3,
    /// The exit-pupil centre in local coordinates.
    exit_pupil: DVec3,
}

impl TiltFrame {
    fn local_from_lens(&self, p: DVec3) -> DVec3 {
        self.pivot + self.r_t * (p - self.pivot)
    }
    fn lens_from_local(&self, p: DVec3) -> DVec3 {
        self.pivot + self.r * (p - self.pivot)
    }
}

impl<'a> RayGenerator<'a> {
    /// Precomputes what every sample of `camera` shares.
    pub fn new(camera: &'a Camera) -> Self {
        let rot = camera
            .mla
            .map_or((0.0, 1.0), |m| m.mla.rotation_rad.sin_cos());
        let tilt = camera.mla.filter(|m| m.mla.is_tilted()).map(|m| {
            let r = m.mla.tilt_matrix();
            let pivot = DVec3::new(m.mla.offset_mm[0], m.mla.offset_mm[1], m.front_z_mm);
            let mut f = TiltFrame {
                r,
                r_t: r.transpose(),
                pivot,
                sensor_normal: r.transpose() * DVec3::Z,
                exit_pupil: DVec3::ZERO,
            };
            f.exit_pupil =
                f.local_from_lens(DVec3::new(0.0, 0.0, camera.first_order.exit_pupil_z_mm));
            f
        });
        let mut generator = Self {
            camera,
            inv_mic_k: 1.0 / mic_magnification(camera).unwrap_or(1.0),
            rot,
            tilt,
            step: None,
            window: BackWindow::new(camera),
        };
        generator.step = generator.lane_step();
        generator
    }

    /// The first half of [`generate`](Self::generate): the ray that leaves the MLA (or, without an
    /// MLA, the sensor) toward the main lens's rear surface, with its weight. The renderer traces
    /// these in blocks.
    #[inline]
    pub fn to_main_lens(
        &self,
        pixel_xy_mm: DVec2,
        aperture_uv: DVec2,
    ) -> Result<CameraRay, SampleLoss> {
        self.to_main_lens_diffracted(pixel_xy_mm, aperture_uv, None)
    }

    /// [`to_main_lens`](Self::to_main_lens), the ray bent at the microlens aperture by
    /// `diffract` = (diffractor, its two uniform numbers) when given (a conventional camera has no
    /// microlens: then it does nothing).
    #[inline]
    pub fn to_main_lens_diffracted(
        &self,
        pixel_xy_mm: DVec2,
        aperture_uv: DVec2,
        diffract: Option<(&Diffractor, DVec2)>,
    ) -> Result<CameraRay, SampleLoss> {
        let camera = self.camera;
        let p = DVec3::new(pixel_xy_mm.x, pixel_xy_mm.y, camera.sensor_z_mm);
        let (ray, weight) = match (&camera.mla, &self.tilt) {
            (None, _) => through_rear_element(camera, p, aperture_uv),
            (Some(_), None) => self.through_microlens(p, aperture_uv, diffract)?,
            (Some(_), Some(f)) => {
                let (r, w) = self.through_microlens(f.local_from_lens(p), aperture_uv, diffract)?;
                let ray = Ray {
                    origin: f.lens_from_local(r.origin),
                    direction: f.r * r.direction,
                };
                (ray, w)
            }
        };
        Ok(CameraRay { ray, weight })
    }

    /// Generates the backward ray for pixel-plane point `pixel_xy_mm` (sensor frame = lens-frame
    /// x, y at the sensor plane) with `aperture_uv` ∈ [0, 1)² choosing the point on the aperture in
    /// front of it, traced through the main lens (scalar exact trace).
    pub fn generate(
        &self,
        pixel_xy_mm: DVec2,
        aperture_uv: DVec2,
    ) -> Result<CameraRay, SampleLoss> {
        let CameraRay { ray, weight } = self.to_main_lens(pixel_xy_mm, aperture_uv)?;
        match trace(&self.camera.state, ray, Direction::Reverse) {
            TraceOutcome::Passed(out) => Ok(CameraRay { ray: out, weight }),
            _ => Err(SampleLoss::MainLens),
        }
    }
}
/// Conventional camera: sample the rear element's clear disc.
fn through_rear_element(camera: &Camera, p: DVec3, uv: DVec2) -> (Ray, f64) {
    let last = camera.state.surfaces.last().expect("lens has surfaces");
    let r = last.semi_diameter_mm;
    let q = sample_disc(uv) * r;
    let target = DVec3::new(q.x, q.y, last.z_mm);
    let area = std::f64::consts::PI * r * r;
    let v = target - p;
    let r2 = v.length_squared();
    let w = v / r2.sqrt();
    (
        Ray {
            origin: p,
            direction: w,
        },
        area * w.z * w.z / r2,
    )
}

/// Concentric mapping of the unit square to the unit disc (Shirley–Chiu): area-preserving.
pub fn sample_disc(uv: DVec2) -> DVec2 {
    let a = 2.0 * uv - DVec2::ONE;
    if a == DVec2::ZERO {
        return DVec2::ZERO;
    }
    let (r, phi) = if a.x.abs() > a.y.abs() {
        (a.x, std::f64::consts::FRAC_PI_4 * (a.y / a.x))
    } else {
        (
            a.y,
            std::f64::consts::FRAC_PI_2 - std::f64::consts::FRAC_PI_4 * (a.x / a.y),
        )
    };
    DVec2::new(r * phi.cos(), r * phi.sin())
}

/// [`sample_disc`] without branches or library trigonometry, for the microlens step's lane loops
/// (hexagonal arrays' disc apertures): returns (x, y) on the unit disc. Both branches of the
/// concentric map are written with one angle θ = π/4 · t, |θ| ≤ π/4 (t the minor/major coordinate
/// ratio): the first gives r (cos θ, sin θ), the second r (cos(π/2 − θ), sin(π/2 − θ)) =
/// r (sin θ, cos θ), so no range reduction is needed and sin θ, cos θ are the short minimax
/// polynomials of fdlibm's `__kernel_sin` / `__kernel_cos` on [−π/4, π/4] (coefficients from
/// fdlibm / musl, error below 2⁻⁵⁸ before the last rounding). It agrees with [`sample_disc`] to a few
/// units in the last place (that one takes libm's sin / cos of the rounded angle π/2 − θ in its
/// second branch); the per-sample and the block microlens paths both use this one, so they agree
/// bit for bit.
#[inline(always)]
pub fn sample_disc_lane(u: f64, v: f64) -> (f64, f64) {
    let (ax, ay) = (2.0 * u - 1.0, 2.0 * v - 1.0);
    let x_major = ax.abs() > ay.abs();
    // r = the major coordinate (signed), t = minor / major ∈ [−1, 1]
    let (r, minor) = (sel(x_major, ax, ay), sel(x_major, ay, ax));
    let zero = r == 0.0; // only at the centre: |major| ≥ |minor|
    let t = sel(zero, 0.0, minor / sel(zero, 1.0, r));
    let theta = std::f64::consts::FRAC_PI_4 * t;
    let (sin, cos) = (kernel_sin(theta), kernel_cos(theta));
    (r * sel(x_major, cos, sin), r * sel(x_major, sin, cos))
}

/// sin x for |x| ≤ π/4: fdlibm's `__kernel_sin` (tail y = 0).
// the coefficients as fdlibm prints them (each rounds to the double it uses)
#[allow(clippy::excessive_precision)]
#[inline(always)]
fn kernel_sin(x: f64) -> f64 {
    const S1: f64 = -1.666_666_666_666_663_243_48e-1;
    const S2: f64 = 8.333_333_333_322_489_461_24e-3;
    const S3: f64 = -1.984_126_982_985_794_931_34e-4;
    const S4: f64 = 2.755_731_370_707_006_767_89e-6;
    const S5: f64 = -2.505_076_025_340_686_341_95e-8;
    const S6: f64 = 1.589_690_995_211_550_102_21e-10;
    let z = x * x;
    let w = z * z;
    let r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    x + z * x * (S1 + z * r)
}

/// cos x for |x| ≤ π/4: fdlibm's `__kernel_cos` in musl's branch-free form (tail y = 0), the
/// 1 − x²/2 step compensated.
// the coefficients as fdlibm prints them (each rounds to the double it uses)
#[allow(clippy::excessive_precision)]
#[inline(always)]
fn kernel_cos(x: f64) -> f64 {
    const C1: f64 = 4.166_666_666_666_660_190_37e-2;
    const C2: f64 = -1.388_888_888_887_410_957_49e-3;
    const C3: f64 = 2.480_158_728_947_672_941_78e-5;
    const C4: f64 = -2.755_731_435_139_066_330_35e-7;
    const C5: f64 = 2.087_572_321_298_174_827_90e-9;
    const C6: f64 = -1.135_964_755_778_819_482_65e-11;
    let z = x * x;
    let w = z * z;
    let r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + z * r)
}

/// MIC magnification 1 + f_m / (d − X): a microlens centre's image on the sensor (its MIC) is the
/// centre's position times this factor. Uses the actual geometry: exit pupil → front principal plane
/// (thick: the curved vertex; thin: the lens plane) and rear principal plane → sensor.
pub fn mic_magnification(camera: &Camera) -> Option<f64> {
    let m = camera.mla?;
    let (front_principal_z, rear_principal_z) = principal_planes_z(&m);
    let gap = front_principal_z - camera.first_order.exit_pupil_z_mm;
    Some(1.0 + (camera.sensor_z_mm - rear_principal_z) / gap)
}

/// Lens-frame z of a microlens's (front, rear) principal planes, untilted array: thick plano-convex
/// lens: the curved vertex and t·(1 − 1/n) behind it; thin model: both at the latter.
pub fn principal_planes_z(m: &PlacedMla) -> (f64, f64) {
    let rear = m.front_z_mm + m.mla.thickness_mm * (1.0 - 1.0 / m.mla.n);
    match m.mla.model {
        MicrolensModel::Thick => (m.front_z_mm, rear),
        MicrolensModel::Thin => (rear, rear),
    }
}

/// Where the chief ray of microlens (i, j) meets the sensor (its MIC), sensor-frame mm, for any tilt:
/// the ray from the exit-pupil centre to the microlens's front principal point leaves its rear
/// principal point parallel (nodal points = principal points, air on both sides). For an untilted
/// array this is the centre times [`mic_magnification`].
pub fn mic_position_mm(camera: &Camera, i: u32, j: u32) -> Option<DVec2> {
    let placed = camera.mla?;
    let mla = placed.mla;
    let (cx, cy) = mla.centre_mm(i, j);
    let (z_front, z_rear) = principal_planes_z(&placed);
    let pivot = DVec3::new(mla.offset_mm[0], mla.offset_mm[1], placed.front_z_mm);
    let r = mla.tilt_matrix();
    let to_lens = |p: DVec3| pivot + r * (p - pivot);
    let front = to_lens(DVec3::new(cx, cy, z_front));
    let rear = to_lens(DVec3::new(cx, cy, z_rear));
    let e = DVec3::new(0.0, 0.0, camera.first_order.exit_pupil_z_mm);
    let u = front - e;
    let hit = rear + u * ((camera.sensor_z_mm - rear.z) / u.z);
    Some(DVec2::new(hit.x, hit.y))
}

impl RayGenerator<'_> {
    /// SPC: choose the microlens whose image cell contains the pixel point, sample its back face,
    /// refract through the flat back and the spherical front (or the thin-lens model). `p` and the
    /// returned ray are in the MLA's local frame (the lens frame unless the array is tilted).
    fn through_microlens(
        &self,
        p: DVec3,
        uv: DVec2,
        diffract: Option<(&Diffractor, DVec2)>,
    ) -> Result<(Ray, f64), SampleLoss> {
        let placed = self.camera.mla.expect("checked by caller");
        let mla = placed.mla;
        let (i, j) = match &self.tilt {
            None => {
                let inv_k = self.inv_mic_k;
                mla.nearest(p.x * inv_k, p.y * inv_k)
            }
            Some(f) => {
                // Invert the MIC projection in the local frame, where the sensor is tilted: the chief
                // ray from the exit pupil E through a microlens's front principal point F leaves its
                // rear principal point P parallel, so p_xy = c + (c − E_xy) τ with
                // τ = (p_z − z_P) / (z_F − E_z), i.e. c = (p_xy + τ E_xy) / (1 + τ).
                let (z_front, z_rear) = principal_planes_z(&placed);
                let tau = (p.z - z_rear) / (z_front - f.exit_pupil.z);
                let e = f.exit_pupil;
                mla.nearest(
                    (p.x + tau * e.x) / (1.0 + tau),
                    (p.y + tau * e.y) / (1.0 + tau),
                )
            }
        }
        .ok_or(SampleLoss::MissedMla)?;
        // Cosine at the sensor: the local direction against the sensor normal.
        let cos_sensor = |w: DVec3| match &self.tilt {
            None => w.z,
            Some(f) => w.dot(f.sensor_normal),
        };
        let (cx, cy) = mla.centre_mm(i, j);
        // This lens's focal length (its type's, in a multi-focus array).
        let f_m = mla.f_m_at_mm(i, j);
        // Aperture: square cell for a rectangular lattice, disc for a hexagonal one.
        let (local, area) = match mla.lattice {
            Lattice::Rectangular => {
                let (s, c) = self.rot;
                let a = (uv - DVec2::splat(0.5)) * mla.diameter_mm;
                (
                    DVec2::new(c * a.x - s * a.y, s * a.x + c * a.y),
                    mla.diameter_mm * mla.diameter_mm,
                )
            }
            Lattice::Hexagonal => {
                let r = 0.5 * mla.diameter_mm;
                let (x, y) = sample_disc_lane(uv.x, uv.y);
                (DVec2::new(x * r, y * r), std::f64::consts::PI * r * r)
            }
        };
        let centre = DVec2::new(cx, cy);
        let aperture = match mla.lattice {
            Lattice::Rectangular => Aperture::Square {
                half_side_mm: 0.5 * mla.diameter_mm,
                rot: self.rot,
            },
            Lattice::Hexagonal => Aperture::Disc {
                radius_mm: 0.5 * mla.diameter_mm,
            },
        };
        let bend = |d: DVec3| match diffract {
            None => Ok(d),
            Some((df, u)) => df
                .deflect(aperture, local, d, u)
                .ok_or(SampleLoss::MissedMla),
        };
        match mla.model {
            MicrolensModel::Thick => {
                // The front cell's preimage on the back face, widened ([`BackWindow`]).
                let (kappa, inv, scale) =
                    self.window
                        .kappa_scale(p.z, placed.back_z_mm, mla.diameter_mm);
                let b = DVec3::new(
                    (centre.x + kappa * p.x) * inv + local.x * scale,
                    (centre.y + kappa * p.y) * inv + local.y * scale,
                    placed.back_z_mm,
                );
                let v = b - p;
                let r2 = v.length_squared();
                let w = v * (1.0 / r2.sqrt());
                let weight = area * (scale * scale) * cos_sensor(w) * w.z / r2;
                // Flat back face: air → glass.
                let w_in = refract(w, DVec3::Z, 1.0 / mla.n).ok_or(SampleLoss::MlaTir)?;
                // Diffraction at the back face's aperture, in the glass.
                let w_in = bend(w_in)?;
                // Spherical front: centre at +z of the front vertex by R.
                let radius = f_m * (mla.n - 1.0);
                let c3 = DVec3::new(centre.x, centre.y, placed.front_z_mm + radius);
                let oc = b - c3;
                let bq = oc.dot(w_in);
                let disc = bq * bq - (oc.length_squared() - radius * radius);
                if disc < 0.0 {
                    return Err(SampleLoss::MissedMla);
                }
                // The ray runs toward −z from inside the sphere: the exit point is the far root.
                let t = -bq + disc.sqrt();
                let hit = b + t * w_in;
                // The aperture: the front cell of this microlens.
                let (lx, ly) = (hit.x - centre.x, hit.y - centre.y);
                let h = 0.5 * mla.diameter_mm;
                let inside = match mla.lattice {
                    Lattice::Rectangular => {
                        let (s, c) = self.rot;
                        (c * lx + s * ly).abs() <= h && (-s * lx + c * ly).abs() <= h
                    }
                    Lattice::Hexagonal => lx * lx + ly * ly <= h * h,
                };
                if !inside {
                    return Err(SampleLoss::MissedMla);
                }
                let normal = (hit - c3) * (1.0 / radius);
                let w_out = refract(w_in, normal, mla.n).ok_or(SampleLoss::MlaTir)?;
                Ok((
                    Ray {
                        origin: hit,
                        direction: w_out,
                    },
                    weight,
                ))
            }
            MicrolensModel::Thin => {
                // Ideal lens at the rear principal plane of the thick lens, so the sensor stays in focus.
                let z_lens = placed.front_z_mm + mla.thickness_mm * (1.0 - 1.0 / mla.n);
                let q = DVec3::new(centre.x + local.x, centre.y + local.y, z_lens);
                let v = q - p;
                let r2 = v.length_squared();
                let w = v / r2.sqrt();
                let weight = area * cos_sensor(w) * w.z / r2;
                // Slopes per unit of travel toward −z.
                let s_in = DVec2::new(w.x, w.y) / -w.z;
                let s_out = s_in - local / f_m;
                let dir = bend(DVec3::new(s_out.x, s_out.y, -1.0).normalize())?;
                Ok((
                    Ray {
                        origin: q,
                        direction: dir,
                    },
                    weight,
                ))
            }
        }
    }
}

/// Lane status of a sample that missed every microlens (or the microlens sphere), in the block
/// status convention of [`crate::optics::batch`] (surface field 0xFFFF: not a main-lens surface).
pub const STATUS_MISSED_MLA: u32 = (MISSED << 16) | 0xFFFF;
/// Lane status of a sample lost to total internal reflection inside a microlens.
pub const STATUS_MLA_TIR: u32 = (TIR << 16) | 0xFFFF;

/// Inputs of [`RayGenerator::to_main_lens_block`], one lane per camera sample: the pixel-plane
/// point (sensor frame, mm) and the aperture sample in [0, 1)².
#[derive(Debug, Clone)]
pub struct SampleBlock {
    /// Pixel-plane x, mm.
    pub x_mm: [f64; BLOCK],
    /// Pixel-plane y, mm.
    pub y_mm: [f64; BLOCK],
    /// Aperture sample u.
    pub u: [f64; BLOCK],
    /// Aperture sample v.
    pub v: [f64; BLOCK],
}

impl Default for SampleBlock {
    fn default() -> Self {
        Self {
            x_mm: [0.0; BLOCK],
            y_mm: [0.0; BLOCK],
            u: [0.5; BLOCK],
            v: [0.5; BLOCK],
        }
    }
}

impl RayGenerator<'_> {
    /// [`RayGenerator::to_main_lens`] for the first `fill` lanes of `samples`: writes each lane's
    /// ray into `out` with status [`ALIVE`] (a lost sample gets [`STATUS_MISSED_MLA`] or
    /// [`STATUS_MLA_TIR`] and meaningless ray numbers) and its weight into `weight`. Bit-identical
    /// to the per-sample call; an untilted array (rectangular or hexagonal, one or three lens
    /// types: every experiment's camera and every FPC design) runs as one vectorised
    /// structure-of-arrays pass over all [`BLOCK`] lanes, a tilted array and a conventional camera
    /// lane by lane over the first `fill`.
    // Lanes index several structure-of-arrays fields at once, so index loops read best here.
    #[allow(clippy::needless_range_loop)]
    pub fn to_main_lens_block(
        &self,
        samples: &SampleBlock,
        fill: usize,
        out: &mut Block,
        weight: &mut [f64; BLOCK],
    ) {
        if let Some(step) = &self.step {
            lane_block(step, samples, out, weight);
            return;
        }
        for l in 0..fill.min(BLOCK) {
            let xy = DVec2::new(samples.x_mm[l], samples.y_mm[l]);
            let uv = DVec2::new(samples.u[l], samples.v[l]);
            match self.to_main_lens(xy, uv) {
                Ok(cr) => {
                    (out.ox[l], out.oy[l], out.oz[l]) = cr.ray.origin.into();
                    (out.dx[l], out.dy[l], out.dz[l]) = cr.ray.direction.into();
                    weight[l] = cr.weight;
                    out.status[l] = ALIVE;
                }
                Err(loss) => {
                    weight[l] = 0.0;
                    out.status[l] = match loss {
                        SampleLoss::MlaTir => STATUS_MLA_TIR,
                        _ => STATUS_MISSED_MLA,
                    };
                }
            }
        }
    }

    /// [`to_main_lens_block`](Self::to_main_lens_block) with every lane bent at its microlens
    /// aperture by `diffractor`, lane l drawing `(u[0][l], u[1][l])`: the same arithmetic as the
    /// per-sample [`to_main_lens_diffracted`](Self::to_main_lens_diffracted), lane by lane (an
    /// untilted rectangular array, one or three lens types, through the vectorised path's lane
    /// functions; a hexagonal one through the per-sample code). Lanes from `fill`
    /// on are marked lost.
    #[allow(clippy::needless_range_loop)]
    pub fn to_main_lens_block_diffracted(
        &self,
        samples: &SampleBlock,
        fill: usize,
        diffractor: &Diffractor,
        u: &[[f64; BLOCK]; 2],
        out: &mut Block,
        weight: &mut [f64; BLOCK],
    ) {
        let fill = fill.min(BLOCK);
        // the vectorised diffracted paths sample square apertures: rectangular arrays only
        let rect = self.step.as_ref().filter(|s| !s.hex);
        if let (Some(s), DiffractionMode::Airy) = (rect, diffractor.mode) {
            // Airy's shift depends on the draw only: drawn first, then the vectorised step.
            let mut kick = [[0.0; BLOCK]; 2];
            diffractor.airy_square_kicks(0.5 * s.diameter, s.aperture_rot, u, &mut kick);
            rect_block_kicked(s, samples, &kick, out, weight);
            out.status[fill..].fill(STATUS_MISSED_MLA);
            return;
        }
        out.status[fill..].fill(STATUS_MISSED_MLA);
        for l in 0..fill {
            let xy = DVec2::new(samples.x_mm[l], samples.y_mm[l]);
            let uv = DVec2::new(samples.u[l], samples.v[l]);
            let ul = DVec2::new(u[0][l], u[1][l]);
            if let Some(s) = rect {
                let lane = (samples.x_mm[l], samples.y_mm[l]);
                let local = s.square_local(uv.x, uv.y);
                let cell = s.cell::<false>(lane);
                let (o, d, w, mut st, c, t) = if s.thick {
                    step_lane::<true>(s, lane, cell, local)
                } else {
                    step_lane::<false>(s, lane, cell, local)
                };
                let mut d = d;
                if st == ALIVE {
                    let aperture = Aperture::Square {
                        half_side_mm: 0.5 * s.diameter,
                        rot: s.aperture_rot,
                    };
                    let local = if s.thick {
                        // the sample's place in the front cell (the back face samples its
                        // preimage, BackWindow), as the scalar path computes it
                        DVec2::new(local.0, local.1)
                    } else {
                        DVec2::new(o.0 - c.0, o.1 - c.1)
                    };
                    match diffractor.deflect(aperture, local, d.into(), ul) {
                        Some(nd) => d = nd.into(),
                        None => st = STATUS_MISSED_MLA,
                    }
                }
                let (o, d, st) = if s.thick {
                    thick_front_lane::<false>(s, o, d, c, t, st)
                } else {
                    (o, d, st)
                };
                (out.ox[l], out.oy[l], out.oz[l]) = o;
                (out.dx[l], out.dy[l], out.dz[l]) = d;
                weight[l] = w;
                out.status[l] = st;
                continue;
            }
            match self.to_main_lens_diffracted(xy, uv, Some((diffractor, ul))) {
                Ok(cr) => {
                    (out.ox[l], out.oy[l], out.oz[l]) = cr.ray.origin.into();
                    (out.dx[l], out.dy[l], out.dz[l]) = cr.ray.direction.into();
                    weight[l] = cr.weight;
                    out.status[l] = ALIVE;
                }
                Err(loss) => {
                    weight[l] = 0.0;
                    out.status[l] = match loss {
                        SampleLoss::MlaTir => STATUS_MLA_TIR,
                        _ => STATUS_MISSED_MLA,
                    };
                }
            }
        }
    }

    /// The constants of the vectorised path, for any untilted array (rectangular or hexagonal,
    /// one or three lens types).
    fn lane_step(&self) -> Option<LaneStep> {
        let placed = self.camera.mla?;
        let m = placed.mla;
        if self.tilt.is_some() {
            return None;
        }
        let type_consts = |t: usize| {
            let f_m = m.f_m_of_type_mm(t);
            let radius = f_m * (m.n - 1.0);
            TypeConsts {
                f_m,
                radius,
                inv_radius: 1.0 / radius,
                sphere_centre_z: placed.front_z_mm + radius,
            }
        };
        let disc_radius = 0.5 * m.diameter_mm;
        Some(LaneStep {
            lookup: MlaLookup::new(&m),
            hex: m.lattice == Lattice::Hexagonal,
            inv_mic_k: self.inv_mic_k,
            sensor_z: self.camera.sensor_z_mm,
            aperture_rot: self.rot,
            diameter: m.diameter_mm,
            disc_radius,
            area: match m.lattice {
                Lattice::Rectangular => m.diameter_mm * m.diameter_mm,
                Lattice::Hexagonal => std::f64::consts::PI * disc_radius * disc_radius,
            },
            back_z: placed.back_z_mm,
            types: [type_consts(0), type_consts(1), type_consts(2)],
            n: m.n,
            eta_in: 1.0 / m.n,
            thin_z: placed.front_z_mm + m.thickness_mm * (1.0 - 1.0 / m.n),
            thick: m.model == MicrolensModel::Thick,
            window: self.window.kappa_scale(
                self.camera.sensor_z_mm,
                placed.back_z_mm,
                m.diameter_mm,
            ),
        })
    }
}

/// One lens type's constants of the microlens step, as the scalar path computes them per sample.
#[derive(Debug, Clone, Copy)]
struct TypeConsts {
    /// Focal length f_t, mm.
    f_m: f64,
    /// Front radius f_t · (n − 1), mm.
    radius: f64,
    /// 1 / radius (the thick microlens's front normal).
    inv_radius: f64,
    /// Lens-frame z of the front sphere's centre, mm.
    sphere_centre_z: f64,
}

/// Per-render constants of the microlens step for an untilted array. Each is the value the scalar
/// path ([`RayGenerator::through_microlens`] with [`Mla::nearest`] and [`Mla::centre_mm`]) computes,
/// so the lane arithmetic below repeats it operation for operation.
///
/// [`Mla::nearest`]: super::mla::Mla::nearest
/// [`Mla::centre_mm`]: super::mla::Mla::centre_mm
#[derive(Debug, Clone, Copy)]
struct LaneStep {
    /// The branch-free lattice lookup (which lens, its centre and type).
    lookup: MlaLookup,
    /// Hexagonal lattice: disc apertures (else square ones).
    hex: bool,
    /// [`RayGenerator`]'s 1 / MIC magnification.
    inv_mic_k: f64,
    sensor_z: f64,
    /// (sin, cos) of the rotation of the square aperture sample.
    aperture_rot: (f64, f64),
    diameter: f64,
    /// Radius of a hexagonal array's disc aperture, diameter / 2.
    disc_radius: f64,
    /// Aperture area: diameter² (square) or π r² (disc).
    area: f64,
    back_z: f64,
    /// Lens types 0, 1, 2 (all three type 0's for a single-focus array).
    types: [TypeConsts; 3],
    n: f64,
    eta_in: f64,
    thin_z: f64,
    thick: bool,
    /// The thick microlens's back-face window, (κ, 1/(1 + κ), side scale) of
    /// [`BackWindow::kappa_scale`] at the sensor plane (one value: the array is untilted).
    window: (f64, f64, f64),
}

impl LaneStep {
    /// The constants of lens type `t` (0, 1 or 2 in f64), by selects.
    #[inline(always)]
    fn type_consts(&self, t: f64) -> TypeConsts {
        // a single-focus array has t = 0 (and three equal entries): selects, no branch
        let [a, b, c] = self.types;
        let pick = |x: f64, y: f64, z: f64| sel(t == 1.0, y, sel(t == 2.0, z, x));
        TypeConsts {
            f_m: pick(a.f_m, b.f_m, c.f_m),
            radius: pick(a.radius, b.radius, c.radius),
            inv_radius: pick(a.inv_radius, b.inv_radius, c.inv_radius),
            sphere_centre_z: pick(a.sphere_centre_z, b.sphere_centre_z, c.sphere_centre_z),
        }
    }

    /// Pixel-plane point → the MLA-frame point whose cell holds its microlens (p / k).
    #[inline(always)]
    fn lens_plane(&self, (px, py): (f64, f64)) -> (f64, f64) {
        (px * self.inv_mic_k, py * self.inv_mic_k)
    }

    /// The microlens cell of pixel-plane point p: Mla::nearest(p / k), centre_mm, lens_type.
    #[inline(always)]
    fn cell<const HEX: bool>(&self, p: (f64, f64)) -> LaneCell {
        let (x, y) = self.lens_plane(p);
        self.lookup.cell::<HEX>(x, y)
    }

    /// The point on the square aperture for sample (u, v), relative to the lens centre.
    #[inline(always)]
    fn square_local(&self, u: f64, v: f64) -> (f64, f64) {
        let (rs, rc) = self.aperture_rot;
        let (ax, ay) = ((u - 0.5) * self.diameter, (v - 0.5) * self.diameter);
        (rc * ax - rs * ay, rs * ax + rc * ay)
    }
}

/// A point or direction as lane scalars (x, y, z).
type Xyz = (f64, f64, f64);

/// [`refract`] without branches: (refracted direction, total internal reflection).
#[inline(always)]
fn refract_lane(d: Xyz, n: Xyz, eta: f64) -> (Xyz, bool) {
    let cos0 = n.0 * d.0 + n.1 * d.1 + n.2 * d.2;
    let flip = cos0 < 0.0;
    let cos_i = sel(flip, -cos0, cos0);
    let nn = (
        sel(flip, -n.0, n.0),
        sel(flip, -n.1, n.1),
        sel(flip, -n.2, n.2),
    );
    let k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
    let tir = k < 0.0;
    let g = sel(tir, 0.0, k).sqrt() - eta * cos_i;
    (
        (
            eta * d.0 + g * nn.0,
            eta * d.1 + g * nn.1,
            eta * d.2 + g * nn.2,
        ),
        tir,
    )
}

/// What the first pass of a lane hands on: origin, direction, weight, status, the microlens
/// centre (cx, cy) and its lens type.
type FirstPass = (Xyz, Xyz, f64, u32, (f64, f64), f64);

/// One lane of the microlens step for pixel-plane point (px, py) in microlens `cell` (its
/// [`MlaLookup`] cell at p / k: Mla::nearest, centre_mm, lens_type) with the aperture point
/// `(loc_x, loc_y)` (relative to the lens centre): (origin, direction, weight, status, centre,
/// type). For the thick microlens, the first
/// of two passes: the ray into the flat back face (origin on it, direction inside the glass), with
/// the microlens centre and type for [`thick_front_lane`] and the status so far (missed the array,
/// or TIR at the back face).
#[inline(always)]
fn step_lane<const THICK: bool>(
    s: &LaneStep,
    (px, py): (f64, f64),
    cell: LaneCell,
    (loc_x, loc_y): (f64, f64),
) -> FirstPass {
    let pz = s.sensor_z;
    let (cx, cy) = (cell.cx_mm, cell.cy_mm);
    let found = cell.found;
    let (bx, by, bz, area) = if THICK {
        // the front cell's preimage on the back face, widened (BackWindow)
        let (kappa, inv, scale) = s.window;
        (
            (cx + kappa * px) * inv + loc_x * scale,
            (cy + kappa * py) * inv + loc_y * scale,
            s.back_z,
            s.area * (scale * scale),
        )
    } else {
        (cx + loc_x, cy + loc_y, s.thin_z, s.area)
    };
    let (vx, vy, vz) = (bx - px, by - py, bz - pz);
    let r2 = vx * vx + vy * vy + vz * vz;
    let len = r2.sqrt();
    let (wx, wy, wz) = if THICK {
        let inv_len = 1.0 / len;
        (vx * inv_len, vy * inv_len, vz * inv_len)
    } else {
        (vx / len, vy / len, vz / len)
    };
    let weight = area * wz * wz / r2;
    if THICK {
        let (w1, tir1) = refract_lane((wx, wy, wz), (0.0, 0.0, 1.0), s.eta_in);
        let status = if !found {
            STATUS_MISSED_MLA
        } else if tir1 {
            STATUS_MLA_TIR
        } else {
            ALIVE
        };
        ((bx, by, bz), w1, weight, status, (cx, cy), cell.lens_type)
    } else {
        let f_m = s.type_consts(cell.lens_type).f_m;
        let (sx, sy) = (wx / -wz, wy / -wz);
        let (ox, oy) = (sx - loc_x / f_m, sy - loc_y / f_m);
        let inv = 1.0 / (ox * ox + oy * oy + 1.0).sqrt();
        let status = if found { ALIVE } else { STATUS_MISSED_MLA };
        (
            (bx, by, bz),
            (ox * inv, oy * inv, -inv),
            weight,
            status,
            (cx, cy),
            cell.lens_type,
        )
    }
}

/// The thick microlens's second pass for one lane: from the back face `b` with direction `w1`
/// inside the glass to the spherical front face of the type-`t` microlens centred at `(cx, cy)`,
/// refracted out. The status: `status` from the first pass if it lost the ray there, else missed
/// (no hit on the sphere), TIR at the front face, or alive.
#[inline(always)]
fn thick_front_lane<const HEX: bool>(
    s: &LaneStep,
    b: Xyz,
    w1: Xyz,
    (cx, cy): (f64, f64),
    t: f64,
    status: u32,
) -> (Xyz, Xyz, u32) {
    let tc = s.type_consts(t);
    let (bx, by, bz) = b;
    let (ox, oy, oz) = (bx - cx, by - cy, bz - tc.sphere_centre_z);
    let bq = ox * w1.0 + oy * w1.1 + oz * w1.2;
    let disc = bq * bq - ((ox * ox + oy * oy + oz * oz) - tc.radius * tc.radius);
    let missed = disc < 0.0;
    let t = -bq + sel(missed, 0.0, disc).sqrt();
    let (hx, hy, hz) = (bx + t * w1.0, by + t * w1.1, bz + t * w1.2);
    // the aperture: the front cell of this microlens (a disc on a hexagonal array)
    let (lx, ly) = (hx - cx, hy - cy);
    let h = 0.5 * s.diameter;
    let outside = if HEX {
        lx * lx + ly * ly > h * h
    } else {
        let (rs, rc) = s.aperture_rot;
        (rc * lx + rs * ly).abs() > h || (-rs * lx + rc * ly).abs() > h
    };
    let normal = (
        (hx - cx) * tc.inv_radius,
        (hy - cy) * tc.inv_radius,
        (hz - tc.sphere_centre_z) * tc.inv_radius,
    );
    let (w2, tir2) = refract_lane(w1, normal, s.n);
    let status = if status != ALIVE {
        status
    } else if missed || outside {
        STATUS_MISSED_MLA
    } else if tir2 {
        STATUS_MLA_TIR
    } else {
        ALIVE
    };
    ((hx, hy, hz), w2, status)
}

/// The microlens step over all lanes of a block (compiled for the baseline CPU and AVX-512 / AVX2
/// clones; `multiversion` takes the first the CPU supports).
#[multiversion::multiversion(targets(
    "x86_64+avx512f+avx512vl+avx512dq+avx2+fma",
    "x86_64+avx2+fma"
))]
fn lane_block(s: &LaneStep, samples: &SampleBlock, out: &mut Block, weight: &mut [f64; BLOCK]) {
    let none = [[0.0; BLOCK]; 2];
    let (k, o, w) = (&none, out, weight);
    match (s.thick, s.hex) {
        (true, false) => _ = step_lanes::<true, false, false, false>(s, samples, k, o, w),
        (false, false) => _ = step_lanes::<false, false, false, false>(s, samples, k, o, w),
        // hexagonal: from two rows, again from four for a block with a lane outside the cells
        (true, true) => {
            if step_lanes::<true, true, false, false>(s, samples, k, o, w) {
                step_lanes::<true, true, true, false>(s, samples, k, o, w);
            }
        }
        (false, true) => {
            if step_lanes::<false, true, false, false>(s, samples, k, o, w) {
                step_lanes::<false, true, true, false>(s, samples, k, o, w);
            }
        }
    }
}

/// [`lane_block`] for a rectangular array with each lane's transverse direction cosines shifted by
/// `kick` at the microlens aperture (Airy diffraction: for a thick microlens inside the glass after
/// the back face, for a thin one after the lens plane); a shift past grazing loses the lane. Same
/// targets.
#[multiversion::multiversion(targets(
    "x86_64+avx512f+avx512vl+avx512dq+avx2+fma",
    "x86_64+avx2+fma"
))]
fn rect_block_kicked(
    s: &LaneStep,
    samples: &SampleBlock,
    kick: &[[f64; BLOCK]; 2],
    out: &mut Block,
    weight: &mut [f64; BLOCK],
) {
    if s.thick {
        step_lanes::<true, false, false, true>(s, samples, kick, out, weight);
    } else {
        step_lanes::<false, false, false, true>(s, samples, kick, out, weight);
    }
}

/// The lane loops of [`lane_block`] and [`rect_block_kicked`] (`HEX`: disc apertures sampled by
/// [`sample_disc_lane`], else square ones, and the lattice lookup from two rows unless `ROWS4`: if
/// a lane lies outside the array's cells, that leaves the block unfinished and returns true, see
/// [`MlaLookup::hex_cell_two_rows`]; `KICKED`: shift the directions by
/// `kick` after the first pass; otherwise `kick` is not read), inlined into each clone.
///
/// The first pass is the whole step for thin microlenses; thick ones refract at their back face
/// there and at their front face in a second pass, as the lens tracer's sphere step does: each
/// lane's chain of four square roots and two divides is split in two, so the loop bodies are short
/// enough for the CPU to overlap lanes. The first pass's statuses go to `st1`, not in place (see
/// the lens kernels' `next_status`: in-place updates become masked stores).
#[inline(always)]
#[allow(clippy::needless_range_loop)]
fn step_lanes<const THICK: bool, const HEX: bool, const ROWS4: bool, const KICKED: bool>(
    s: &LaneStep,
    samples: &SampleBlock,
    kick: &[[f64; BLOCK]; 2],
    out: &mut Block,
    weight: &mut [f64; BLOCK],
) -> bool {
    let mut undecided = false;
    let mut centre = ([0.0; BLOCK], [0.0; BLOCK]);
    let mut lens_type = [0.0; BLOCK];
    let mut st1 = [ALIVE; BLOCK];
    for l in 0..BLOCK {
        let xy = (samples.x_mm[l], samples.y_mm[l]);
        let cell = if HEX && !ROWS4 {
            let (x, y) = s.lens_plane(xy);
            let cell = s.lookup.hex_cell_two_rows(x, y);
            undecided |= !cell.found;
            cell
        } else {
            s.cell::<HEX>(xy)
        };
        let local = if HEX {
            let (x, y) = sample_disc_lane(samples.u[l], samples.v[l]);
            (x * s.disc_radius, y * s.disc_radius)
        } else {
            s.square_local(samples.u[l], samples.v[l])
        };
        let (o, d, w, st, c, t) = step_lane::<THICK>(s, xy, cell, local);
        (out.ox[l], out.oy[l], out.oz[l]) = o;
        weight[l] = w;
        if KICKED {
            let (a, b) = (d.0 + kick[0][l], d.1 + kick[1][l]);
            let t = 1.0 - a * a - b * b;
            let evanescent = t <= 0.0;
            let z = sel(evanescent, 0.0, t).sqrt().copysign(d.2);
            (out.dx[l], out.dy[l], out.dz[l]) = (a, b, z);
            st1[l] = if st == ALIVE && evanescent {
                STATUS_MISSED_MLA
            } else {
                st
            };
        } else {
            (out.dx[l], out.dy[l], out.dz[l]) = d;
            st1[l] = st;
        }
        if THICK {
            (centre.0[l], centre.1[l]) = c;
            lens_type[l] = t;
        }
    }
    if undecided {
        // a lane outside the array's cells: the whole block again, from four rows
        return true;
    }
    if !THICK {
        out.status = st1;
        return false;
    }
    for l in 0..BLOCK {
        let (b, w1) = (
            (out.ox[l], out.oy[l], out.oz[l]),
            (out.dx[l], out.dy[l], out.dz[l]),
        );
        let (h, w2, st) =
            thick_front_lane::<HEX>(s, b, w1, (centre.0[l], centre.1[l]), lens_type[l], st1[l]);
        (out.ox[l], out.oy[l], out.oz[l]) = h;
        (out.dx[l], out.dy[l], out.dz[l]) = w2;
        out.status[l] = st;
    }
    false
}
