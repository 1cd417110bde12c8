//! [`QuantileTable`]: the inverse of an [`InverseCdf`] tabulated directly, so that a draw is one
//! small-table load, one load pair and a linear interpolation: no search and no divide (the
//! diffraction samplers' cost, see `PERFORMANCE.md`, "Diffraction").
//!
//! The quantile function Q(u) = x is sampled at knots that are uniform inside each of [`TOP`]
//! cells of u ∈ [0, 1), cell j holding 2^s_j sub-cells, and interpolated linearly in u between
//! them. Where the pattern is bright Q is smooth and one sub-cell suffices; near a dark ring the
//! tabulated CDF flattens, Q steepens and bends, and the cell is halved until, at every node of
//! the CDF inside it, the interpolation is within [`TOL_STEPS`] node spacings in x *and* within
//! 2⁻²⁰ in probability of the exact inverse (both are piecewise linear in u, so their largest
//! difference is at one of those nodes), or until its sub-cells carry 2⁻²⁰ of the probability
//! ([`MAX_SPLIT`]). Only at the centres of the dark rings does that floor bind: there the
//! interpolation spreads each 2⁻²⁰ of the light evenly across the flat part of the CDF (about
//! ±0.026 in x = k a ρ at the Airy pattern's first zero, 0.7 % of its radius) instead of by its
//! near-zero slope. Every knot is a value of the exact inverse, so the table's CDF meets the
//! exact one at all knots and differs from it by at most 2⁻²⁰ anywhere (the Kolmogorov–Smirnov
//! distance between the two). Beyond the tabulated CDF's last node the exact inverse's 1/x tail
//! is computed, as in [`InverseCdf`].
//!
//! Knots are kept in f32: relative rounding 6e-8, i.e. below 1.2e-5 at x = 200, a thousandth of
//! the CDF tables' node spacing, while halving the memory the lookups touch.
use super::table::InverseCdf;

/// Top-level cells per unit u (a power of two, so u · TOP and its floor are exact).
pub const TOP: usize = 4096;
/// The most halvings of a top cell: sub-cells of 2⁻²⁰ probability at the finest.
pub const MAX_SPLIT: u32 = 8;
/// The interpolation's largest allowed error in x, in node spacings of the tabulated CDF (its
/// largest error in probability is one finest sub-cell, 2⁻²⁰).
pub const TOL_STEPS: f64 = 0.5;

/// A direct quantile table of an [`InverseCdf`]'s exact inverse.
#[derive(Debug, Clone)]
pub struct QuantileTable {
    /// Per top cell: the index of its first knot in `knots` (high 27 bits) and its halvings s
    /// (low 5 bits).
    head: Vec<u32>,
    /// Q at the knots, cell by cell (a cell's last knot is the next cell's first).
    knots: Vec<f32>,
    /// The CDF's last tabulated value: beyond it, the tail's closed form.
    c_max: f64,
    /// x_max (1 − c_max): the tail is x = this / (1 − u).
    tail: f64,
}

impl QuantileTable {
    /// The quantile table of `cdf`'s exact inverse.
    pub fn new(cdf: &InverseCdf) -> Self {
        let nodes = cdf.nodes();
        let c_max = nodes[nodes.len() - 1];
        let step = cdf.step();
        let tol = TOL_STEPS * step;
        let tol_u = (TOP as f64 * f64::from(1u32 << MAX_SPLIT)).recip();
        // cells wholly beyond c_max are never read
        let cells = ((c_max * TOP as f64).floor() as usize + 1).min(TOP);
        let mut head = Vec::with_capacity(cells);
        let mut knots: Vec<f32> = Vec::new();
        for j in 0..cells {
            let (u0, u1) = (j as f64 / TOP as f64, (j + 1) as f64 / TOP as f64);
            // the CDF's nodes inside the cell (where the exact inverse bends)
            let first = nodes.partition_point(|&c| c <= u0);
            let last = nodes.partition_point(|&c| c < u1);
            let inner: Vec<(f64, f64)> =
                (first..last).map(|i| (nodes[i], i as f64 * step)).collect();
            let mut s = 0;
            let sub = loop {
                let n = 1usize << s;
                let width = (u1 - u0) / n as f64;
                let sub: Vec<f64> = (0..=n)
                    // as stored (f32), so that the check sees the rounding
                    .map(|k| f64::from(cdf.sample(u0 + k as f64 * width) as f32))
                    .collect();
                let fits = inner.iter().all(|&(u, x)| {
                    let g = (u - u0) / width;
                    let k = (g as usize).min(n - 1);
                    let f = g - k as f64;
                    let lerp = sub[k] + f * (sub[k + 1] - sub[k]);
                    (lerp - x).abs() <= tol && (cdf.cdf_at(lerp) - u).abs() <= tol_u
                });
                if fits || s == MAX_SPLIT {
                    break sub;
                }
                s += 1;
            };
            // a cell's first knot is the previous cell's last
            if j > 0 {
                knots.pop();
            }
            head.push(((knots.len() as u32) << 5) | s);
            knots.extend(sub.iter().map(|&x| x as f32));
        }
        assert!(
            knots.len() < 1 << 27,
            "quantile table of {} knots",
            knots.len()
        );
        Self {
            head,
            knots,
            c_max,
            tail: cdf.x_max() * (1.0 - c_max),
        }
    }

    /// The x whose CDF is `u` ∈ [0, 1): the tabulated quantile, interpolated (beyond the
    /// tabulated CDF, 0.2–0.3 % of the draws, the tail's closed form on a branch).
    #[inline(always)]
    pub fn sample(&self, u: f64) -> f64 {
        if u >= self.c_max {
            return self.tail / (1.0 - u).max(f64::MIN_POSITIVE);
        }
        let t = u * TOP as f64;
        let j = (t as usize).min(self.head.len() - 1);
        let h = self.head[j];
        // exact: a power-of-two scale of the fraction
        let g = (t - j as f64) * f64::from(1u32 << (h & 31));
        let k = g as usize;
        let f = g - k as f64;
        let i = (h >> 5) as usize + k;
        let (x0, x1) = (f64::from(self.knots[i]), f64::from(self.knots[i + 1]));
        x0 + f * (x1 - x0)
    }

    /// [`sample`](Self::sample) for every entry of `u`, into `x` (same values).
    pub fn sample_into(&self, u: &[f64], x: &mut [f64]) {
        for (x, &u) in x.iter_mut().zip(u) {
            *x = self.sample(u);
        }
    }

    /// Knots held (for tests and tuning notes).
    pub fn knot_count(&self) -> usize {
        self.knots.len()
    }

    /// The halvings of top cell `j` (for tests and tuning notes).
    pub fn halvings(&self, j: usize) -> u32 {
        self.head[j] & 31
    }

    /// Top cells held.
    pub fn cells(&self) -> usize {
        self.head.len()
    }
}
