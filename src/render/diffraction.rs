//! [`RenderDiffraction`]: the per-render setup of diffraction ([`crate::optics::diffraction`]) —
//! the main lens split at its aperture stop for every traced wavelength, the diffractors of the
//! stop and of the microlenses, and the block step that bends the rays crossing the stop.
//!
//! The main lens is traced backwards (sensor → scene) in two parts per wavelength: the surfaces
//! behind the stop down to the stop (whose clip test ends the first part: the ray then sits on the
//! stop plane), the stop's deflection, then the surfaces in front of it. Each sample draws its two
//! uniform numbers per site from its own stream ([`crate::render::sampler::diffraction_block`]),
//! so diffracted renders are deterministic and resumable like the rest.
use glam::{DVec2, DVec3};

use super::main_lens::MainLensTracing;
use super::RenderError;
use crate::camera::config::Camera;
use crate::camera::mla::MicrolensModel;
use crate::optics::batch::f64x::Block;
use crate::optics::batch::{BlockTracer, ALIVE, BLOCK, MISSED};
use crate::optics::diffraction::{airy, azimuth, Aperture, DiffractionMode};
use crate::optics::diffraction::{DiffractionSettings, Diffractor};
use crate::optics::dispersion::IndexLine;
use crate::optics::Direction;

/// Lane status of a ray whose diffraction at the stop was evanescent (surface field 0xFFFE: not a
/// lens surface).
pub const STATUS_EVANESCENT: u32 = (MISSED << 16) | 0xFFFE;

/// One traced wavelength's stop: the main lens behind and in front of it, and its diffractor.
#[derive(Debug, Clone)]
pub struct StopPass {
    /// Surfaces from the stop to the rear element (traced first, backwards).
    pub rear: BlockTracer,
    /// Surfaces in front of the stop.
    pub front: BlockTracer,
    /// The stop's diffractor at this pass's wavelength.
    pub diffractor: Diffractor,
}

/// Diffraction prepared for one render (absent when the mode is off).
#[derive(Debug, Clone)]
pub struct RenderDiffraction {
    /// Per main-lens pass (one, or three with dispersion), the split lens; `None`: the stop does
    /// not diffract.
    pub stop: Option<Vec<StopPass>>,
    /// Stop radius, mm.
    pub stop_radius_mm: f64,
    /// Per pass, the microlens diffractor; `None`: the microlenses do not diffract (or there are
    /// none).
    pub mla: Option<Vec<Diffractor>>,
}

/// The vacuum wavelengths of the main-lens passes: the index line (or `--wavelength-nm`), or with
/// dispersion the channels' lines.
pub fn pass_wavelengths_nm(
    camera: &Camera,
    settings: &DiffractionSettings,
    dispersion: bool,
) -> Result<Vec<f64>, RenderError> {
    let line = IndexLine::named(&camera.lens.index_line);
    if dispersion {
        let line = line.ok_or_else(|| {
            RenderError::Settings(format!(
                "dispersion: lens {:?} gives its indices at line {:?}; only d and e are supported",
                camera.lens.name, camera.lens.index_line
            ))
        })?;
        return Ok(line.rgb_nm().to_vec());
    }
    match (settings.wavelength_nm, line) {
        (Some(l), _) => Ok(vec![l]),
        (None, Some(line)) => Ok(vec![line.line_nm]),
        (None, None) => Err(RenderError::Settings(format!(
            "diffraction: lens {:?} names index line {:?} (not d or e); give --wavelength-nm",
            camera.lens.name, camera.lens.index_line
        ))),
    }
}

/// `tracer` split at surface `stop`: (surfaces `stop..`, surfaces `..stop`).
fn split(tracer: &BlockTracer, stop: usize) -> (BlockTracer, BlockTracer) {
    match tracer {
        BlockTracer::F64(l) => {
            let (mut rear, mut front) = (l.clone(), l.clone());
            rear.surfaces.drain(..stop);
            front.surfaces.truncate(stop);
            (BlockTracer::F64(rear), BlockTracer::F64(front))
        }
        BlockTracer::F32(l) => {
            let (mut rear, mut front) = (l.clone(), l.clone());
            rear.surfaces.drain(..stop);
            front.surfaces.truncate(stop);
            (BlockTracer::F32(rear), BlockTracer::F32(front))
        }
    }
}

impl RenderDiffraction {
    /// The setup for `camera` traced by `lenses` (whose passes are at `wavelengths_nm`); `None`
    /// when the mode is off.
    pub fn new(
        camera: &Camera,
        lenses: &MainLensTracing,
        settings: &DiffractionSettings,
        wavelengths_nm: &[f64],
    ) -> Result<Option<Self>, RenderError> {
        settings.validate().map_err(RenderError::Settings)?;
        if !settings.at_stop() && !settings.at_mla() {
            return Ok(None);
        }
        let stop_index = camera.state.stop_index;
        let stop_surface = &camera.state.surfaces[stop_index];
        let passes = lenses.passes();
        let stop = settings.at_stop().then(|| {
            passes
                .iter()
                .zip(wavelengths_nm)
                .map(|(p, &nm)| {
                    let (rear, front) = split(p.tracer, stop_index);
                    StopPass {
                        rear,
                        front,
                        diffractor: Diffractor::new(
                            settings.mode,
                            nm,
                            stop_surface.n_before,
                            settings.hurb_gamma,
                        )
                        .expect("mode is not off"),
                    }
                })
                .collect()
        });
        let mla = match (&camera.mla, settings.at_mla()) {
            (Some(m), true) => {
                // Thick microlens: the aperture is its flat back face and the bent ray runs on in
                // the glass; thin: the lens plane, in air.
                let n = match m.mla.model {
                    MicrolensModel::Thick => m.mla.n,
                    MicrolensModel::Thin => 1.0,
                };
                Some(
                    wavelengths_nm
                        .iter()
                        .map(|&nm| {
                            Diffractor::new(settings.mode, nm, n, settings.hurb_gamma)
                                .expect("mode is not off")
                        })
                        .collect(),
                )
            }
            _ => None,
        };
        Ok(Some(Self {
            stop,
            stop_radius_mm: stop_surface.semi_diameter_mm,
            mla,
        }))
    }

    /// Traces `b` backwards through the main lens of pass `k`, bending every live lane at the stop
    /// with its uniform numbers `u` (lane l: `(u[0][l], u[1][l])`).
    // Lanes index several structure-of-arrays fields at once.
    #[allow(clippy::needless_range_loop)]
    pub fn trace_with_stop(&self, k: usize, b: &mut Block, u: &[[f64; BLOCK]; 2]) {
        let pass = &self.stop.as_ref().expect("stop diffraction on")[k];
        pass.rear.trace(b, Direction::Reverse);
        if pass.diffractor.mode == DiffractionMode::Airy {
            airy_disc_block(&pass.diffractor, self.stop_radius_mm, b, u);
            pass.front.trace(b, Direction::Reverse);
            return;
        }
        let aperture = Aperture::Disc {
            radius_mm: self.stop_radius_mm,
        };
        for l in 0..BLOCK {
            if b.status[l] != ALIVE {
                continue;
            }
            let d = DVec3::new(b.dx[l], b.dy[l], b.dz[l]);
            let local = DVec2::new(b.ox[l], b.oy[l]);
            match pass
                .diffractor
                .deflect(aperture, local, d, DVec2::new(u[0][l], u[1][l]))
            {
                Some(nd) => (b.dx[l], b.dy[l], b.dz[l]) = nd.into(),
                None => b.status[l] = STATUS_EVANESCENT,
            }
        }
        pass.front.trace(b, Direction::Reverse);
    }
}

/// Airy diffraction at a disc of radius `radius_mm` for every live lane of `b` (on the disc's
/// plane), lane l drawing `(u[0][l], u[1][l])`: [`Diffractor::deflect`]'s Airy arithmetic as two
/// lane loops, the shifts from the tables for every lane (radius: [`airy::quantiles`], azimuth:
/// [`azimuth::cos_sin_turns_in`]; a dead lane's shift is garbage), then [`kick_block`].
// Lanes index several structure-of-arrays fields at once.
#[allow(clippy::needless_range_loop)]
fn airy_disc_block(df: &Diffractor, radius_mm: f64, b: &mut Block, u: &[[f64; BLOCK]; 2]) {
    let ka = df.k_per_mm * radius_mm;
    let table = airy::quantiles();
    let turns = azimuth::table();
    let mut kick = [[0.0f64; BLOCK]; 2];
    for l in 0..BLOCK {
        let rho = table.sample(u[0][l]) / ka;
        let (c, s) = azimuth::cos_sin_turns_in(turns, u[1][l]);
        (kick[0][l], kick[1][l]) = (rho * c, rho * s);
    }
    kick_block(b, &kick);
}

/// Every lane's transverse direction cosines shifted by `kick` (the z sign kept, as
/// [`crate::optics::diffraction::apply_kick`]), without branches: a live lane whose shift is past
/// grazing gets [`STATUS_EVANESCENT`]; dead lanes' numbers are garbage and they stay dead.
/// Compiled for the baseline CPU and AVX-512 / AVX2 clones.
#[multiversion::multiversion(targets(
    "x86_64+avx512f+avx512vl+avx512dq+avx2+fma",
    "x86_64+avx2+fma"
))]
#[allow(clippy::needless_range_loop)]
fn kick_block(b: &mut Block, kick: &[[f64; BLOCK]; 2]) {
    for l in 0..BLOCK {
        let (a, bb) = (b.dx[l] + kick[0][l], b.dy[l] + kick[1][l]);
        let t = 1.0 - a * a - bb * bb;
        let evanescent = t <= 0.0;
        b.dz[l] = if evanescent { 0.0 } else { t }.sqrt().copysign(b.dz[l]);
        (b.dx[l], b.dy[l]) = (a, bb);
        b.status[l] = if evanescent && b.status[l] == ALIVE {
            STATUS_EVANESCENT
        } else {
            b.status[l]
        };
    }
}
