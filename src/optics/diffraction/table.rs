//! [`InverseCdf`]: exact inverse-CDF sampling of a radial or one-sided distribution given its
//! cumulative distribution on a uniform grid, with a 1/x tail beyond the grid.
//!
//! Between grid nodes the CDF is taken as linear (the density piecewise constant), so a sample is
//! the exact inverse of that piecewise-linear CDF: find the node interval holding `u`, interpolate
//! inside it. A guide table jumps to (or just below) the right interval, then three branch-free
//! comparisons and, rarely, a forward scan finish the search. The guide has two parts so that its
//! cells hold few nodes everywhere: [`GUIDE`] cells uniform in u below u_t = [`BODY`] (the
//! patterns' cores), and beyond, cells uniform in v = 1 / (1 − u), in which the 1/x tails' nodes
//! are evenly spaced (x ≈ c v), [`TAIL_NODES`] nodes per cell (a small guide stays in the L1
//! cache; the comparisons then read one or two cache lines of the CDF). Where a pattern has a dark
//! ring its CDF is flat and a cell spans many nodes: a longer scan, over a u-range of little
//! probability. Beyond the last node `x_max` both Fraunhofer patterns here fall off as 1 − F ∝ 1/x
//! (their envelopes, with the oscillation averaged), so `u > F(x_max)` maps to
//! `x = x_max (1 − F(x_max)) / (1 − u)`: continuous at `x_max` and the asymptotic law's exact
//! inverse.

/// Guide cells per unit u below u_t (a power of two, so u · GUIDE and its floor are exact).
pub const GUIDE: usize = 8192;
/// u_t: the guide's uniform part ends here (GUIDE · BODY is an integer).
pub const BODY: f64 = 0.875;
/// Mean tail nodes per guide cell beyond u_t.
pub const TAIL_NODES: f64 = 2.0;

/// A tabulated CDF on `x = i · step`, `i = 0 … n − 1`, with its guide table.
#[derive(Debug, Clone)]
pub struct InverseCdf {
    step: f64,
    /// The CDF at the nodes, then two padding entries of +∞ (for the branch-free comparisons).
    cdf: Vec<f64>,
    /// Node count (without the padding).
    nodes: usize,
    /// Guide cells per unit v = 1 / (1 − u) beyond u_t.
    tail_per_v: f64,
    /// `guide[j]`: a node `i` with `cdf[i] ≤` every u of cell j (the last one with `cdf[i] ≤` the
    /// cell's lower end, less half a cell in the tail against rounding in v).
    guide: Vec<u16>,
}

/// Index of the uniform guide's first tail cell.
const BODY_CELLS: usize = (GUIDE as f64 * BODY) as usize;
/// v = 1 / (1 − u) at u_t.
const V_BODY: f64 = 1.0 / (1.0 - BODY);

impl InverseCdf {
    /// The table of `cdf` (non-decreasing, `cdf[0] = 0`, last value < 1) on nodes `i · step`.
    pub fn new(step: f64, mut cdf: Vec<f64>) -> Self {
        let nodes = cdf.len();
        assert!(
            nodes <= usize::from(u16::MAX),
            "table of {nodes} nodes: the guide holds u16"
        );
        let c_max = cdf[nodes - 1];
        // About one tail cell per node: nodes beyond u_t over the v-range they span.
        let first_tail = cdf.partition_point(|&c| c < BODY);
        let v_max = 1.0 / (1.0 - c_max);
        let tail_per_v =
            ((nodes - first_tail.min(nodes - 1)) as f64 / (v_max - V_BODY).max(1.0) / TAIL_NODES)
                .clamp(1.0, 1024.0);
        let tail_cells = ((v_max - V_BODY).max(0.0) * tail_per_v).ceil() as usize + 1;
        let lower = |j: usize| -> f64 {
            if j < BODY_CELLS {
                j as f64 / GUIDE as f64
            } else {
                let v = V_BODY + ((j - BODY_CELLS) as f64 - 0.5) / tail_per_v;
                1.0 - 1.0 / v.max(1.0)
            }
        };
        let mut guide = Vec::with_capacity(BODY_CELLS + tail_cells);
        let mut i = 0usize;
        for j in 0..BODY_CELLS + tail_cells {
            let u = lower(j);
            while i + 1 < nodes && cdf[i + 1] <= u {
                i += 1;
            }
            guide.push(i as u16);
        }
        cdf.extend([f64::INFINITY; 2]);
        Self {
            step,
            cdf,
            nodes,
            tail_per_v,
            guide,
        }
    }

    /// The last node's abscissa.
    pub fn x_max(&self) -> f64 {
        (self.nodes - 1) as f64 * self.step
    }

    /// The tabulated CDF at `x` (linear between nodes; the 1/x tail beyond `x_max`).
    pub fn cdf_at(&self, x: f64) -> f64 {
        let last = self.nodes - 1;
        let c_max = self.cdf[last];
        if x >= self.x_max() {
            return 1.0 - (1.0 - c_max) * self.x_max() / x;
        }
        let t = x / self.step;
        let i = (t.floor() as usize).min(last - 1);
        let f = t - i as f64;
        self.cdf[i] + f * (self.cdf[i + 1] - self.cdf[i])
    }

    /// The x whose CDF is `u` ∈ [0, 1).
    #[inline]
    pub fn sample(&self, u: f64) -> f64 {
        self.sample_lane(u)
    }

    /// [`sample`](Self::sample) for every entry of `u`, into `x` (same values): the lanes are
    /// independent and their branches rare, so the CPU overlaps their table loads.
    pub fn sample_into(&self, u: &[f64], x: &mut [f64]) {
        for (x, &u) in x.iter_mut().zip(u) {
            *x = self.sample_lane(u);
        }
    }

    /// The search without a branch in the common case: the tail's closed form and the guide's two
    /// parts are computed both ways and selected, three comparisons without branches follow the
    /// guide's node (the padding is +∞), and a scan only past them.
    #[inline(always)]
    fn sample_lane(&self, u: f64) -> f64 {
        let last = self.nodes - 1;
        let c_max = self.cdf[last];
        let beyond = u >= c_max;
        let x_beyond = self.x_max() * (1.0 - c_max) / (1.0 - u).max(f64::MIN_POSITIVE);
        // searched with u = 0 when beyond the table (result discarded)
        let u_in = if beyond { 0.0 } else { u };
        let body = (u_in * GUIDE as f64) as usize;
        let tail = BODY_CELLS + ((1.0 / (1.0 - u_in) - V_BODY) * self.tail_per_v) as usize;
        let cell = if u_in < BODY {
            body
        } else {
            tail.min(self.guide.len() - 1)
        };
        // The interval: the last node i with cdf[i] ≤ u (i < last, as cdf[last] = c_max > u).
        let mut i = usize::from(self.guide[cell]);
        i += usize::from(self.cdf[i + 1] <= u_in);
        i += usize::from(self.cdf[i + 1] <= u_in);
        i += usize::from(self.cdf[i + 1] <= u_in);
        while self.cdf[i + 1] <= u_in {
            i += 1;
        }
        let (c0, c1) = (self.cdf[i], self.cdf[i + 1]);
        let f = if c1 > c0 {
            (u_in - c0) / (c1 - c0)
        } else {
            0.0
        };
        let x = (i as f64 + f) * self.step;
        if beyond {
            x_beyond
        } else {
            x
        }
    }

    /// The CDF at the nodes `i · step` (for tests).
    pub fn nodes(&self) -> &[f64] {
        &self.cdf[..self.nodes]
    }

    /// The node spacing.
    pub fn step(&self) -> f64 {
        self.step
    }
}
