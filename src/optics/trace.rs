//! Exact ray tracing (f64) through a [`LensState`], object→image ([`Direction::Forward`]) or
//! image→object ([`Direction::Reverse`]) in one walker.
//!
//! Each step: intersect the surface (analytic for planes/spheres, Newton for aspheres), test the
//! clear semi-diameter (the stop's radius for the stop), then refract with vector Snell
//! `d' = η d + (sqrt(k) − η cosθ) N`, `k = 1 − η²(1 − cos²θ)`, `η = n_in/n_out`; `k < 0` is total
//! internal reflection. No allocation and no NaN: every ray ends as a [`TraceOutcome`].
use std::ops::Range;

use glam::DVec3;
use serde::Serialize;

use super::lens::{LensState, SurfaceKind};
use super::profile::{IntersectError, NewtonSettings};

/// A ray in the lens frame: origin (mm) and unit direction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Ray {
    /// Origin, lens frame, mm.
    pub origin: DVec3,
    /// Unit direction, lens frame.
    pub direction: DVec3,
}

impl Ray {
    /// A ray from origin and direction (the direction is normalised).
    pub fn new(origin: DVec3, direction: DVec3) -> Self {
        Self {
            origin,
            direction: direction.normalize_or_zero(),
        }
    }
    /// The point at parameter `t` (mm along the ray).
    pub fn at(&self, t: f64) -> DVec3 {
        self.origin + t * self.direction
    }
    /// Parameter where the ray crosses the plane z = `z_mm` (`None` if parallel to it).
    pub fn t_at_z(&self, z_mm: f64) -> Option<f64> {
        (self.direction.z != 0.0).then(|| (z_mm - self.origin.z) / self.direction.z)
    }
}

/// Walking direction through the surface list.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    /// Object → image (increasing surface index).
    Forward,
    /// Image → object (decreasing surface index): the renderer traces from the sensor.
    Reverse,
}

/// How a traced ray ended. `surface` is the index in the state's surface list.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum TraceOutcome {
    /// Went through; the ray starts at the intercept with the last surface traced, direction after it.
    Passed(Ray),
    /// Blocked by the clear aperture (or the stop) of `surface`.
    Vignetted {
        /// Surface index.
        surface: usize,
    },
    /// Total internal reflection at `surface`.
    Tir {
        /// Surface index.
        surface: usize,
    },
    /// The line does not meet `surface` (or the input ray is not finite / has zero direction).
    Missed {
        /// Surface index.
        surface: usize,
    },
    /// Newton iteration for the aspheric `surface` did not converge.
    NoConvergence {
        /// Surface index.
        surface: usize,
    },
}

impl TraceOutcome {
    /// The output ray if the trace passed.
    pub fn passed(self) -> Option<Ray> {
        match self {
            TraceOutcome::Passed(r) => Some(r),
            _ => None,
        }
    }
    /// Short status word: `passed`, `vignetted`, `tir`, `missed`, `no_convergence`.
    pub fn status(&self) -> &'static str {
        match self {
            TraceOutcome::Passed(_) => "passed",
            TraceOutcome::Vignetted { .. } => "vignetted",
            TraceOutcome::Tir { .. } => "tir",
            TraceOutcome::Missed { .. } => "missed",
            TraceOutcome::NoConvergence { .. } => "no_convergence",
        }
    }
    /// Surface index where the ray stopped (`None` when passed).
    pub fn surface(&self) -> Option<usize> {
        match *self {
            TraceOutcome::Passed(_) => None,
            TraceOutcome::Vignetted { surface }
            | TraceOutcome::Tir { surface }
            | TraceOutcome::Missed { surface }
            | TraceOutcome::NoConvergence { surface } => Some(surface),
        }
    }
}

/// One surface intercept recorded by a [`TraceLog`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Intercept {
    /// Surface index.
    pub surface: usize,
    /// Intercept point, lens frame, mm.
    pub position: DVec3,
    /// Unit direction after the surface.
    pub direction: DVec3,
}

/// Receives surface intercepts during a trace (for `--verbose` and drawings).
pub trait TraceLog {
    /// Called after each surface the ray got through.
    fn record(&mut self, intercept: Intercept);
}

/// A log that records nothing (compiled away).
pub struct NoLog;
impl TraceLog for NoLog {
    #[inline(always)]
    fn record(&mut self, _: Intercept) {}
}
impl TraceLog for Vec<Intercept> {
    fn record(&mut self, intercept: Intercept) {
        self.push(intercept);
    }
}

/// Vector Snell refraction of unit `d` at unit normal `n` (any orientation), `eta = n_in / n_out`.
/// `None` on total internal reflection.
#[inline(always)]
pub fn refract(d: DVec3, n: DVec3, eta: f64) -> Option<DVec3> {
    let mut cos_i = n.dot(d);
    let mut nn = n;
    if cos_i < 0.0 {
        cos_i = -cos_i;
        nn = -n;
    }
    let k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
    if k < 0.0 {
        return None;
    }
    Some(eta * d + (k.sqrt() - eta * cos_i) * nn)
}

/// Traces through all surfaces in `direction` with default Newton settings and no log.
#[inline]
pub fn trace(state: &LensState, ray: Ray, direction: Direction) -> TraceOutcome {
    trace_range(
        state,
        ray,
        0..state.surfaces.len(),
        direction,
        NewtonSettings::default(),
        &mut NoLog,
    )
}

/// Traces through all surfaces, recording every intercept.
pub fn trace_logged(
    state: &LensState,
    ray: Ray,
    direction: Direction,
) -> (TraceOutcome, Vec<Intercept>) {
    let mut log = Vec::with_capacity(state.surfaces.len());
    let out = trace_range(
        state,
        ray,
        0..state.surfaces.len(),
        direction,
        NewtonSettings::default(),
        &mut log,
    );
    (out, log)
}

/// The walker: traces through surfaces `range` (indices into `state.surfaces`), ascending for
/// [`Direction::Forward`], descending for [`Direction::Reverse`]. The ray is in the lens frame.
#[inline]
pub fn trace_range<L: TraceLog>(
    state: &LensState,
    ray: Ray,
    range: Range<usize>,
    direction: Direction,
    newton: NewtonSettings,
    log: &mut L,
) -> TraceOutcome {
    let first = match direction {
        Direction::Forward => range.start,
        Direction::Reverse => range.end.saturating_sub(1),
    };
    let len2 = ray.direction.length_squared();
    if !(ray.origin.is_finite() && ray.direction.is_finite() && len2 > 0.0) {
        return TraceOutcome::Missed { surface: first };
    }
    let mut o = ray.origin;
    let mut d = ray.direction / len2.sqrt();
    let n_surf = range.len();
    for step in 0..n_surf {
        let i = match direction {
            Direction::Forward => range.start + step,
            Direction::Reverse => range.end - 1 - step,
        };
        let s = &state.surfaces[i];
        let (n_in, n_out) = match direction {
            Direction::Forward => (s.n_before, s.n_after),
            Direction::Reverse => (s.n_after, s.n_before),
        };
        let p = DVec3::new(o.x, o.y, o.z - s.z_mm);
        let (t, normal) = match s.profile.intersect(p, d, newton) {
            Ok(v) => v,
            Err(IntersectError::Missed) => return TraceOutcome::Missed { surface: i },
            Err(IntersectError::NoConvergence) => {
                return TraceOutcome::NoConvergence { surface: i }
            }
        };
        let hit = p + t * d;
        if hit.x * hit.x + hit.y * hit.y > s.semi_diameter_mm * s.semi_diameter_mm {
            return TraceOutcome::Vignetted { surface: i };
        }
        if s.kind == SurfaceKind::Refracting && n_in != n_out {
            match refract(d, normal, n_in / n_out) {
                Some(nd) => d = nd,
                None => return TraceOutcome::Tir { surface: i },
            }
        }
        o = DVec3::new(hit.x, hit.y, hit.z + s.z_mm);
        log.record(Intercept {
            surface: i,
            position: o,
            direction: d,
        });
    }
    TraceOutcome::Passed(Ray {
        origin: o,
        direction: d,
    })
}
