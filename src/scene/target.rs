//! Built-in planar calibration targets: procedural reflectance patterns on the unit UV square,
//! antialiased by an exact box filter (for straight edges) over a square footprint.
//!
//! UV frame: (0, 0) is the lower-left corner, u to the right, v up; a target of size `size_mm` maps
//! the unit square to `size_mm` × `size_mm` (see [`super::mesh::TriangleMesh::quad`]).
//! A target's value is a radiance in [`dark`, `bright`] (targets are self-luminous in plenosim:
//! the renderer uses texture values as emitted radiance).
use glam::DVec2;
use std::f64::consts::PI;

/// Default filter footprint (UV units): 1/1024 of the target width.
pub const DEFAULT_FOOTPRINT_UV: f64 = 1.0 / 1024.0;

/// Fraction of the square `[−w/2, w/2]²` lying on the positive side of a straight edge at signed
/// distance `d` from the square's centre, for an edge with unit normal `n` (exact box filter).
///
/// The projection `n·p` of a uniform point of the square is the sum of two uniform variables on
/// `[−a, a]` and `[−b, b]` (`a = |n_x|·w/2`, `b = |n_y|·w/2`), whose distribution is a trapezoid;
/// the coverage is its CDF at `d`.
pub fn box_edge_coverage(d: f64, n: DVec2, w: f64) -> f64 {
    let (mut a, mut b) = (n.x.abs() * 0.5 * w, n.y.abs() * 0.5 * w);
    if a < b {
        std::mem::swap(&mut a, &mut b);
    }
    if a <= 0.0 {
        return if d > 0.0 {
            1.0
        } else if d < 0.0 {
            0.0
        } else {
            0.5
        };
    }
    let s = d;
    if s <= -(a + b) {
        0.0
    } else if s >= a + b {
        1.0
    } else if b < 1e-12 * a {
        (s + a) / (2.0 * a)
    } else if s < -(a - b) {
        (s + a + b).powi(2) / (8.0 * a * b)
    } else if s <= a - b {
        (s + a) / (2.0 * a)
    } else {
        1.0 - (a + b - s).powi(2) / (8.0 * a * b)
    }
}

/// ∫₀ˣ of the unit-period-`p` square wave that is 1 on `[0, p/2)` of each period.
fn square_wave_integral(x: f64, p: f64) -> f64 {
    let k = (x / p).floor();
    let r = x - k * p;
    k * 0.5 * p + r.min(0.5 * p)
}

/// Exact box-filter coverage in 1D of bars (1 on the first half of each period `p`, starting at
/// `x0`) restricted to `[x0, x1]`, over the window `[x − w/2, x + w/2]`.
fn bars_coverage(x: f64, w: f64, x0: f64, x1: f64, p: f64) -> f64 {
    let lo = (x - 0.5 * w).max(x0);
    let hi = (x + 0.5 * w).min(x1);
    if hi <= lo {
        return 0.0;
    }
    (square_wave_integral(hi - x0, p) - square_wave_integral(lo - x0, p)) / w
}

/// Exact 1D box-filter coverage of the interval `[x0, x1]` over `[x − w/2, x + w/2]`.
fn interval_coverage(x: f64, w: f64, x0: f64, x1: f64) -> f64 {
    let lo = (x - 0.5 * w).max(x0);
    let hi = (x + 0.5 * w).min(x1);
    ((hi - lo) / w).max(0.0)
}

/// A Siemens star: `spokes` dark sectors alternating with `spokes` bright ones, each of angular
/// width π/`spokes`, inside the disc of radius 0.5 centred at (0.5, 0.5); bright outside the disc.
/// Angle θ is measured from +u toward +v; the dark sectors are `θ mod (2π/N) ∈ [0, π/N)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SiemensStar {
    /// Number of dark sectors (the paper uses 4).
    pub spokes: u32,
    /// Radiance of the dark sectors.
    pub dark: f32,
    /// Radiance of the bright sectors and the surround.
    pub bright: f32,
}

impl Default for SiemensStar {
    fn default() -> Self {
        Self {
            spokes: 4,
            dark: 0.0,
            bright: 1.0,
        }
    }
}

impl SiemensStar {
    /// Hard-edged value at `uv` (1 = bright, 0 = dark) — the ideal pattern, no filtering.
    pub fn is_bright(&self, uv: DVec2) -> bool {
        let p = uv - DVec2::splat(0.5);
        if p.length() > 0.5 {
            return true;
        }
        let sector = PI / self.spokes.max(1) as f64;
        let theta = p.y.atan2(p.x).rem_euclid(2.0 * PI);
        (theta / sector).floor() as i64 % 2 == 1
    }

    /// Box-filtered bright fraction over a square footprint of side `footprint_uv` centred at
    /// `uv`. Exact where at most one edge crosses the footprint; within a footprint of the centre
    /// (where all spokes meet) it tends to 0.5.
    pub fn bright_fraction(&self, uv: DVec2, footprint_uv: f64) -> f64 {
        let sector = PI / self.spokes.max(1) as f64;
        self.bright_fraction_by(uv, footprint_uv, |m| (m * sector).sin_cos())
    }

    /// (sin, cos) of the sector boundaries m·π/N for m = 0 ..= 2N + 1, for
    /// [`SiemensStar::bright_fraction_tabulated`].
    pub fn boundary_table(&self) -> Vec<(f64, f64)> {
        let sector = PI / self.spokes.max(1) as f64;
        (0..=2 * u64::from(self.spokes.max(1)) + 1)
            .map(|m| (m as f64 * sector).sin_cos())
            .collect()
    }

    /// [`SiemensStar::bright_fraction`] with the boundaries' sines and cosines looked up in
    /// `table` (from [`SiemensStar::boundary_table`]; computed where it has no entry): the same
    /// bits without trigonometry per call.
    pub fn bright_fraction_tabulated(
        &self,
        uv: DVec2,
        footprint_uv: f64,
        table: &[(f64, f64)],
    ) -> f64 {
        let sector = PI / self.spokes.max(1) as f64;
        self.bright_fraction_by(uv, footprint_uv, |m| {
            table
                .get(m as usize)
                .copied()
                .unwrap_or_else(|| (m * sector).sin_cos())
        })
    }

    /// The box-filtered fraction with `boundary(m)` = (sin, cos) of m·π/N (m a whole number).
    #[inline(always)]
    fn bright_fraction_by(
        &self,
        uv: DVec2,
        footprint_uv: f64,
        boundary: impl Fn(f64) -> (f64, f64),
    ) -> f64 {
        let w = footprint_uv.max(1e-12);
        let p = uv - DVec2::splat(0.5);
        let r = p.length();
        let sector = PI / self.spokes.max(1) as f64;
        // θ in [0, 2π): atan2 gives (−π, π], where `rem_euclid(2π)` is exactly this branch (the
        // remainder of |θ| < 2π is θ itself) without its fmod call
        let theta = p.y.atan2(p.x);
        let theta = if theta < 0.0 { theta + 2.0 * PI } else { theta };
        let k = (theta / sector).floor();
        let own_bright = k as i64 % 2 == 1;
        // Nearest sector boundary (a ray from the centre at angle θb) and the distance to it:
        // |n · p| for its unit normal n at θb = m · sector, equal to r sin|θ − θb| as
        // |θ − θb| ≤ sector / 2 ≤ π/2 puts the foot of the perpendicular on the ray
        let phi = theta - k * sector;
        let m = if phi < 0.5 * sector { k } else { k + 1.0 };
        let (sin_b, cos_b) = boundary(m);
        let n = DVec2::new(-sin_b, cos_b);
        let d = n.dot(p).abs();
        let own = box_edge_coverage(d, n, w);
        let inside = if own_bright { own } else { 1.0 - own };
        // Outer rim: the disc edge, normal radial.
        let radial = if r > 0.0 { p / r } else { DVec2::X };
        let in_disc = box_edge_coverage(0.5 - r, radial, w);
        in_disc * inside + (1.0 - in_disc)
    }

    /// Filtered radiance at `uv`.
    pub fn radiance(&self, uv: DVec2, footprint_uv: f64) -> f32 {
        self.radiance_of_fraction(self.bright_fraction(uv, footprint_uv))
    }

    /// [`SiemensStar::radiance`] with the boundaries from `table` (see
    /// [`SiemensStar::bright_fraction_tabulated`]).
    pub fn radiance_tabulated(&self, uv: DVec2, footprint_uv: f64, table: &[(f64, f64)]) -> f32 {
        self.radiance_of_fraction(self.bright_fraction_tabulated(uv, footprint_uv, table))
    }

    fn radiance_of_fraction(&self, bright_fraction: f64) -> f32 {
        self.dark + (self.bright - self.dark) * bright_fraction as f32
    }
}

/// plenosim's resolution chart on the unit square (v up):
/// - upper left: a dark square of side 0.3 centred at (0.25, 0.75), rotated by
///   [`ResolutionChart::SLANT_DEG`] (four slanted edges for edge-spread / MTF measurements);
/// - upper right: a uniform patch at mid radiance `(dark + bright)/2` on `[0.55, 0.95]²`;
/// - lower half: line-pair groups k = 0..4 at `u ∈ [0.05 + 0.2333·k, +0.2]`, period
///   `0.04 / 2^k` (5, 10, 20, 40 line pairs per group): vertical bars (varying along u) in
///   `v ∈ [0.27, 0.45]`, horizontal bars (varying along v) in `v ∈ [0.05, 0.23]`.
///
/// A chart of size `s` mm has periods `0.04·s / 2^k` mm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResolutionChart {
    /// Radiance of dark features.
    pub dark: f32,
    /// Radiance of the background.
    pub bright: f32,
}

impl Default for ResolutionChart {
    fn default() -> Self {
        Self {
            dark: 0.0,
            bright: 1.0,
        }
    }
}

impl ResolutionChart {
    /// Rotation of the slanted square (degrees, counter-clockwise).
    pub const SLANT_DEG: f64 = 5.0;
    /// Number of line-pair groups per row.
    pub const GROUPS: usize = 4;

    /// Period (UV units) of line-pair group `k`.
    pub fn period_uv(k: usize) -> f64 {
        0.04 / (1u32 << k) as f64
    }

    /// u range of line-pair group `k`.
    pub fn group_u_range(k: usize) -> (f64, f64) {
        let u0 = 0.05 + k as f64 * (0.7 / 3.0);
        (u0, u0 + 0.2)
    }

    /// Dark fraction (0 = background, 1 = dark) box-filtered over a square of side `footprint_uv`.
    pub fn dark_fraction(&self, uv: DVec2, footprint_uv: f64) -> f64 {
        let w = footprint_uv.max(1e-12);
        // Slanted square: nearest of its four edges decides (exact away from the corners).
        let c = DVec2::new(0.25, 0.75);
        let (s, co) = Self::SLANT_DEG.to_radians().sin_cos();
        let q = uv - c;
        let local = DVec2::new(co * q.x + s * q.y, -s * q.x + co * q.y);
        let half = 0.15;
        let dx = half - local.x.abs();
        let dy = half - local.y.abs();
        let mut dark = if dx.min(dy) > -w {
            // Normal of the nearest edge, in UV.
            let (d, n_local) = if dx < dy {
                (dx, DVec2::X)
            } else {
                (dy, DVec2::Y)
            };
            let n = DVec2::new(
                co * n_local.x - s * n_local.y,
                s * n_local.x + co * n_local.y,
            );
            box_edge_coverage(d, n, w)
        } else {
            0.0
        };
        // Grey patch counts as half dark.
        dark +=
            0.5 * interval_coverage(uv.x, w, 0.55, 0.95) * interval_coverage(uv.y, w, 0.55, 0.95);
        // Line-pair groups.
        for k in 0..Self::GROUPS {
            let (u0, u1) = Self::group_u_range(k);
            let p = Self::period_uv(k);
            // Vertical bars: vary along u.
            dark += bars_coverage(uv.x, w, u0, u1, p) * interval_coverage(uv.y, w, 0.27, 0.45);
            // Horizontal bars: vary along v.
            dark += interval_coverage(uv.x, w, u0, u1) * bars_coverage(uv.y, w, 0.05, 0.23, p);
        }
        dark.clamp(0.0, 1.0)
    }

    /// Filtered radiance at `uv`.
    pub fn radiance(&self, uv: DVec2, footprint_uv: f64) -> f32 {
        let f = self.dark_fraction(uv, footprint_uv) as f32;
        self.bright + (self.dark - self.bright) * f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute-force box filter of a hard-edged indicator by `m × m` point samples.
    fn supersample(f: impl Fn(DVec2) -> bool, uv: DVec2, w: f64, m: usize) -> f64 {
        let mut hits = 0usize;
        for i in 0..m {
            for j in 0..m {
                let o = DVec2::new(
                    (i as f64 + 0.5) / m as f64 - 0.5,
                    (j as f64 + 0.5) / m as f64 - 0.5,
                );
                if f(uv + w * o) {
                    hits += 1;
                }
            }
        }
        hits as f64 / (m * m) as f64
    }

    #[test]
    fn edge_coverage_matches_supersampling() {
        for &ang in &[0.0f64, 0.3, 0.785, 1.2] {
            let n = DVec2::new(ang.cos(), ang.sin());
            for &d in &[-0.6, -0.3, -0.05, 0.0, 0.1, 0.4, 0.7] {
                let exact = box_edge_coverage(d, n, 1.0);
                let ss = supersample(|p| n.dot(p) + d > 0.0, DVec2::ZERO, 1.0, 400);
                assert!(
                    (exact - ss).abs() < 4e-3,
                    "ang {ang} d {d}: {exact} vs {ss}"
                );
            }
        }
    }

    /// The tabulated boundaries give the same bits as computing them, for any spoke count, at
    /// random points and on the boundaries themselves (including θ just below 2π).
    #[test]
    fn tabulated_star_equals_direct() {
        let mut h = 0x9E37_79B9_u64;
        let mut next = || {
            h ^= h << 13;
            h ^= h >> 7;
            h ^= h << 17;
            (h >> 11) as f64 / (1u64 << 53) as f64
        };
        for spokes in [1u32, 3, 4, 7, 36] {
            let star = SiemensStar {
                spokes,
                ..SiemensStar::default()
            };
            let table = star.boundary_table();
            let mut points: Vec<DVec2> = (0..2000).map(|_| DVec2::new(next(), next())).collect();
            for m in 0..=2 * spokes {
                let a = m as f64 * PI / spokes as f64;
                points.push(DVec2::splat(0.5) + 0.3 * DVec2::new(a.cos(), a.sin()));
            }
            points.push(DVec2::new(0.9, 0.5 - 1e-17));
            for uv in points {
                for w in [1e-3, 0.02] {
                    let (a, b) = (
                        star.bright_fraction(uv, w),
                        star.bright_fraction_tabulated(uv, w, &table),
                    );
                    assert_eq!(a.to_bits(), b.to_bits(), "{spokes} spokes at {uv}");
                }
            }
        }
    }

    #[test]
    fn chart_matches_supersampling_on_bars() {
        let chart = ResolutionChart::default();
        let w = 0.004;
        let hard = |p: DVec2| chart.dark_fraction(p, 1e-9) > 0.5;
        for &uv in &[
            DVec2::new(0.061, 0.36),
            DVec2::new(0.3, 0.1012),
            DVec2::new(0.5123, 0.33),
            DVec2::new(0.1, 0.6003),
        ] {
            let f = chart.dark_fraction(uv, w);
            let ss = supersample(hard, uv, w, 200);
            assert!((f - ss).abs() < 0.02, "{uv}: {f} vs {ss}");
        }
    }
}
