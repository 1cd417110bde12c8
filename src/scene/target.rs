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

/// Per-star tables of [`SiemensStar::bright_fraction_fast`]: the sector boundaries' (sin, cos)
/// and, over the diamond angle in bins, the sector at each bin's start.
#[derive(Clone, Debug, PartialEq)]
pub struct StarTables {
    /// (sin, cos) of the boundary angle m·π/N for m = (j − 1) mod 2N, j = 0 ..= 2N + 2: the
    /// boundaries k0 − 1 ..= k0 + 2 of sector k0 and its neighbours are the four entries from
    /// j = k0 on, with no wrapping.
    boundaries: Vec<(f64, f64)>,
    /// Bins per unit of diamond angle.
    bins_per_unit: f64,
    /// Sector at the start of each bin (4 · `bins_per_unit` bins).
    first_sector: Vec<u32>,
}

/// Diamond angle of `p` in [0, 4): the position of p/(|x| + |y|) along the unit diamond,
/// counter-clockwise from +x; increasing with θ, one divide, no trigonometry (0 at the origin).
#[inline(always)]
fn diamond_angle(p: DVec2) -> f64 {
    let s = p.x.abs() + p.y.abs();
    if s == 0.0 {
        return 0.0;
    }
    let x = p.x / s;
    if p.y >= 0.0 {
        1.0 - x
    } else {
        3.0 + x
    }
}

impl StarTables {
    /// The table bin of `p` (from the star's centre).
    #[inline(always)]
    fn bin(&self, p: DVec2) -> usize {
        ((diamond_angle(p) * self.bins_per_unit) as usize).min(self.first_sector.len() - 1)
    }

    /// Whether the sector k0 at the start of `bin` is odd (bright), and the (sin, cos) of the
    /// boundaries k0 − 1, k0, k0 + 1 and k0 + 2.
    #[inline(always)]
    fn around(&self, bin: usize) -> (bool, &[(f64, f64)]) {
        let k0 = self.first_sector[bin] as usize;
        (k0 % 2 == 1, &self.boundaries[k0..k0 + 4])
    }
}

/// Lanes per pass of [`SiemensStar::bright_fraction_batch`].
const STAR_LANES: usize = 64;

/// [`SiemensStar::bright_fraction_batch`] over one chunk of at most [`STAR_LANES`] points, in four
/// passes: the table bins (vectorised), the table rows (scalar loads, stored as columns), each
/// lane's nearest edge and whether the footprint clears it and the rim (vectorised, no divide),
/// and the box filter for the lanes that do not (one by one: about 1 % of a star's points at
/// the default footprint). A cleared lane's fraction is exactly 0 or 1 either way.
/// Compiled for the baseline CPU and AVX-512 / AVX2 clones (`multiversion` takes the first the
/// CPU supports).
#[multiversion::multiversion(targets(
    "x86_64+avx512f+avx512vl+avx512dq+avx2+fma",
    "x86_64+avx2+fma"
))]
fn star_chunk(star: &SiemensStar, tables: &StarTables, uv: &[DVec2], w: f64, out: &mut [f64]) {
    let n = uv.len().min(STAR_LANES).min(out.len());
    let w = w.max(MIN_FOOTPRINT_UV);
    let mut p = [DVec2::ZERO; STAR_LANES];
    let mut bin = [0usize; STAR_LANES];
    for l in 0..n {
        p[l] = uv[l] - DVec2::splat(0.5);
        bin[l] = tables.bin(p[l]);
    }
    let mut odd = [false; STAR_LANES];
    let mut sin = [[0.0; STAR_LANES]; 4];
    let mut cos = [[0.0; STAR_LANES]; 4];
    for l in 0..n {
        let (o, row) = tables.around(bin[l]);
        odd[l] = o;
        for (j, &(s, c)) in row.iter().enumerate() {
            (sin[j][l], cos[j][l]) = (s, c);
        }
    }
    let column = |l: usize, j: usize| (sin[j][l], cos[j][l]);
    let row = |l: usize| [column(l, 0), column(l, 1), column(l, 2), column(l, 3)];
    let mut hard = [false; STAR_LANES];
    let mut n_hard = 0;
    for l in 0..n {
        let (bright, d, normal) = nearest_edge(p[l], odd[l], &row(l));
        // the footprint's reach across the edge (a + b of `box_edge_coverage`) and across the rim
        let reach = normal.x.abs() * 0.5 * w + normal.y.abs() * 0.5 * w;
        let clear = d >= reach && reach > 0.0 && star.well_inside_rim(p[l], w);
        out[l] = if bright { 1.0 } else { 0.0 };
        hard[l] = !clear;
        n_hard += !clear as usize;
    }
    if n_hard > 0 {
        for l in 0..n {
            if hard[l] {
                let (bright, d, normal) = nearest_edge(p[l], odd[l], &row(l));
                out[l] = star.combine(bright, d, normal, p[l], w);
            }
        }
    }
}

/// The footprint floor of the targets' box filters (UV units).
const MIN_FOOTPRINT_UV: f64 = 1e-12;

/// The edge that decides the coverage at `p` (from the star's centre), given the table's sector
/// k0 at p's bin (`k0_odd`: whether it is bright) and the (sin, cos) of boundaries
/// k0 − 1 ..= k0 + 2 (`row`): whether p's sector is bright, the distance to the nearer of the
/// sector's two boundaries and that boundary's unit normal. The sector k ∈ {k0 − 1, k0, k0 + 1}
/// follows from the signs of the cross products with boundaries k0 and k0 + 1. Every choice is
/// a select, so [`star_chunk`]'s lane loop vectorises.
#[inline(always)]
fn nearest_edge(p: DVec2, k0_odd: bool, row: &[(f64, f64); 4]) -> (bool, f64, DVec2) {
    // n_m · p for the unit normal n_m = (−sin, cos) of boundary m: ≥ 0 on its sector's side
    let side = |(s, c): (f64, f64)| c * p.y - s * p.x;
    let sides = [side(row[0]), side(row[1]), side(row[2]), side(row[3])];
    // k = k0 − 1 (below), k0 + 1 (above) or k0: boundary k is row[k − k0 + 1]
    let below = sides[1] < 0.0;
    let above = !below && sides[2] >= 0.0;
    let pick = |v: [f64; 4], j: usize| {
        if below {
            v[j - 1]
        } else if above {
            v[j + 1]
        } else {
            v[j]
        }
    };
    let (to_start, to_end) = (pick(sides, 1), -pick(sides, 2));
    // the nearer of boundaries k and k + 1
    let sin = [row[0].0, row[1].0, row[2].0, row[3].0];
    let cos = [row[0].1, row[1].1, row[2].1, row[3].1];
    // (constant indices into `pick`: a variable one would keep the arrays in memory)
    let (sin_b, cos_b) = if to_start <= to_end {
        (pick(sin, 1), pick(cos, 1))
    } else {
        (pick(sin, 2), pick(cos, 2))
    };
    let normal = DVec2::new(-sin_b, cos_b);
    // the sector count 2N is even, so k's parity is k0's, flipped by a step of one
    let bright = k0_odd ^ (below || above);
    (bright, to_start.min(to_end).abs(), normal)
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
        let w = footprint_uv.max(MIN_FOOTPRINT_UV);
        let p = uv - DVec2::splat(0.5);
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
        let (sin_b, cos_b) = (m * sector).sin_cos();
        let n = DVec2::new(-sin_b, cos_b);
        self.combine(own_bright, n.dot(p).abs(), n, p, w)
    }

    /// Tables for [`SiemensStar::bright_fraction_fast`].
    pub fn tables(&self) -> StarTables {
        let n_sectors = 2 * self.spokes.max(1) as usize;
        let sector = PI / self.spokes.max(1) as f64;
        // A sector spans at least 0.5·sector in diamond-angle units (dθ/d(diamond) ≤ 2), so 4·N
        // bins per unit make every bin narrower than half a sector: at most one boundary per bin.
        let bins_per_unit = (4 * self.spokes.max(1)).max(256) as usize;
        let first_sector = (0..4 * bins_per_unit)
            .map(|b| {
                let d = b as f64 / bins_per_unit as f64;
                let (x, y) = if d < 2.0 {
                    (1.0 - d, 1.0 - (1.0 - d).abs())
                } else {
                    (d - 3.0, -(1.0 - (d - 3.0).abs()))
                };
                let theta = y.atan2(x).rem_euclid(2.0 * PI);
                ((theta / sector).floor() as usize).min(n_sectors - 1) as u32
            })
            .collect();
        StarTables {
            boundaries: (0..n_sectors + 3)
                .map(|j| (((j + n_sectors - 1) % n_sectors) as f64 * sector).sin_cos())
                .collect(),
            bins_per_unit: bins_per_unit as f64,
            first_sector,
        }
    }

    /// [`SiemensStar::bright_fraction`] without trigonometry: the sector from a table indexed by
    /// the diamond angle (one divide) and corrected by the signs of the two boundaries' cross
    /// products with the point, the boundaries' sines and cosines from `tables` (made by
    /// [`SiemensStar::tables`] for this star). It agrees with `bright_fraction` to rounding: the
    /// two can disagree on the sector only within rounding of a boundary, where both give the
    /// edge's coverage of one half.
    pub fn bright_fraction_fast(&self, uv: DVec2, footprint_uv: f64, tables: &StarTables) -> f64 {
        let w = footprint_uv.max(MIN_FOOTPRINT_UV);
        let p = uv - DVec2::splat(0.5);
        let (odd, row) = tables.around(tables.bin(p));
        let (bright, d, normal) = nearest_edge(p, odd, row.try_into().expect("four boundaries"));
        self.combine(bright, d, normal, p, w)
    }

    /// [`SiemensStar::bright_fraction_fast`] of many points: `out[i]` for `uv[i]`, the same
    /// values bit for bit (vectorised over chunks of 64 points). Panics if the lengths differ.
    pub fn bright_fraction_batch(
        &self,
        uv: &[DVec2],
        footprint_uv: f64,
        tables: &StarTables,
        out: &mut [f64],
    ) {
        assert_eq!(uv.len(), out.len(), "one output per point");
        for (uv, out) in uv.chunks(STAR_LANES).zip(out.chunks_mut(STAR_LANES)) {
            star_chunk(self, tables, uv, footprint_uv, out);
        }
    }

    /// [`SiemensStar::radiance`] through [`SiemensStar::bright_fraction_fast`].
    pub fn radiance_fast(&self, uv: DVec2, footprint_uv: f64, tables: &StarTables) -> f32 {
        self.radiance_of_fraction(self.bright_fraction_fast(uv, footprint_uv, tables))
    }

    /// The bright fraction at `p` (from the centre) in a sector (`own_bright`) whose nearest
    /// boundary, of unit normal `n`, is at distance `d`, with the disc's rim.
    #[inline(always)]
    fn combine(&self, own_bright: bool, d: f64, n: DVec2, p: DVec2, w: f64) -> f64 {
        let own = box_edge_coverage(d, n, w);
        let inside = if own_bright { own } else { 1.0 - own };
        // Outer rim: the disc edge, normal radial. Well inside it the coverage is 1 without
        // the root.
        if self.well_inside_rim(p, w) {
            return inside;
        }
        let r = p.length();
        let radial = if r > 0.0 { p / r } else { DVec2::X };
        let in_disc = box_edge_coverage(0.5 - r, radial, w);
        in_disc * inside + (1.0 - in_disc)
    }

    /// Whether the footprint `w` at `p` (from the centre) lies well inside the disc: 0.5 − r ≥ w,
    /// beyond its reach across the rim, w·(|n_x| + |n_y|)/2 ≤ w/√2.
    #[inline(always)]
    fn well_inside_rim(&self, p: DVec2, w: f64) -> bool {
        w < 0.5 && p.length_squared() <= (0.5 - w) * (0.5 - w)
    }

    /// Filtered radiance at `uv`.
    pub fn radiance(&self, uv: DVec2, footprint_uv: f64) -> f32 {
        self.radiance_of_fraction(self.bright_fraction(uv, footprint_uv))
    }

    /// Radiance of a bright fraction: `dark` at 0, `bright` at 1.
    pub fn radiance_of_fraction(&self, bright_fraction: f64) -> f32 {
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
        let w = footprint_uv.max(MIN_FOOTPRINT_UV);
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

    /// Uniform numbers in [0, 1) from a xorshift64 stream started at `h`.
    fn uniform(mut h: u64) -> impl FnMut() -> f64 {
        move || {
            h ^= h << 13;
            h ^= h >> 7;
            h ^= h << 17;
            (h >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// The table-driven star agrees with the atan2 one for any spoke count, at random points,
    /// on and beside the boundaries (including θ just below 2π) and near the rim: the sector
    /// lookup matches atan2's except within rounding of a boundary.
    #[test]
    fn fast_star_equals_direct() {
        let mut next = uniform(0x9E37_79B9_u64);
        for spokes in [1u32, 2, 3, 4, 7, 36, 500] {
            let star = SiemensStar {
                spokes,
                ..SiemensStar::default()
            };
            let tables = star.tables();
            let mut points: Vec<DVec2> = (0..4000).map(|_| DVec2::new(next(), next())).collect();
            for m in 0..=2 * spokes {
                let a = m as f64 * PI / spokes as f64;
                for da in [0.0, 1e-13, -1e-13, 1e-7, -1e-7] {
                    for r in [0.3, 0.4995, 0.5] {
                        points.push(
                            DVec2::splat(0.5) + r * DVec2::new((a + da).cos(), (a + da).sin()),
                        );
                    }
                }
            }
            points.push(DVec2::new(0.9, 0.5 - 1e-17));
            points.push(DVec2::splat(0.5));
            let (mut differ, total) = (0, 2 * points.len());
            for uv in points {
                for w in [1e-3, 0.02] {
                    let (a, b) = (
                        star.bright_fraction(uv, w),
                        star.bright_fraction_fast(uv, w, &tables),
                    );
                    assert!(
                        (a - b).abs() < 1e-12,
                        "{spokes} spokes at {uv}, w {w}: {a} vs {b}"
                    );
                    differ += (a != b) as usize;
                }
                let hard = star.bright_fraction_fast(uv, 1e-14, &tables) > 0.5;
                let p = uv - DVec2::splat(0.5);
                let theta = p.y.atan2(p.x).rem_euclid(2.0 * PI);
                let off = (theta / (PI / spokes as f64)).fract();
                if p.length() < 0.49 && off > 1e-9 && off < 1.0 - 1e-9 {
                    assert_eq!(hard, star.is_bright(uv), "{spokes} spokes at {uv}");
                }
            }
            // most values are the same bits (the two differ in which of two equal boundary
            // distances they take, and on the boundaries' rounding)
            assert!(
                20 * differ < total,
                "{spokes} spokes: {differ} of {total} values differ"
            );
        }
    }

    /// The vectorised batch gives the single-point values bit for bit: at random points (most
    /// of them clear of every edge), on the boundaries, at the rim and the centre, outside the
    /// disc and at non-finite points, for several spoke counts and footprints, in chunks that
    /// are not multiples of the vector width.
    #[test]
    fn star_batch_equals_single_points() {
        let mut next = uniform(0x2545_F491_4F6C_DD1D_u64);
        for spokes in [2u32, 4, 36, 500] {
            let star = SiemensStar {
                spokes,
                dark: 0.1,
                bright: 0.9,
            };
            let tables = star.tables();
            let mut points: Vec<DVec2> = (0..3000)
                .map(|_| DVec2::new(1.2 * next() - 0.1, 1.2 * next() - 0.1))
                .collect();
            for m in 0..2 * spokes {
                let a = m as f64 * PI / spokes as f64;
                for r in [0.0, 1e-4, 0.2, 0.4999, 0.5, 0.5004] {
                    points.push(DVec2::splat(0.5) + r * DVec2::new(a.cos(), a.sin()));
                }
            }
            points.extend([
                DVec2::splat(f64::NAN),
                DVec2::new(0.3, f64::INFINITY),
                DVec2::new(f64::NEG_INFINITY, 0.5),
            ]);
            for w in [1.0 / 1024.0, 0.02, 0.0, 0.7] {
                let single: Vec<u64> = points
                    .iter()
                    .map(|&uv| star.bright_fraction_fast(uv, w, &tables).to_bits())
                    .collect();
                for chunk in [1, 37, 64, 300] {
                    let mut out = vec![f64::NAN; points.len()];
                    for (p, o) in points.chunks(chunk).zip(out.chunks_mut(chunk)) {
                        star.bright_fraction_batch(p, w, &tables, o);
                    }
                    let batch: Vec<u64> = out.iter().map(|v| v.to_bits()).collect();
                    assert!(
                        batch == single,
                        "{spokes} spokes, w {w}, chunks of {chunk}: batch differs"
                    );
                }
                // the points split into edge and clear ones, so both passes ran
                let partial = single
                    .iter()
                    .filter(|&&b| f64::from_bits(b) > 0.0 && f64::from_bits(b) < 1.0)
                    .count();
                if spokes == 4 && w == 0.02 {
                    assert!(partial > 50 && partial < 2500, "{partial} partial values");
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
