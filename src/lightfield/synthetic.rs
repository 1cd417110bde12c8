//! Analytic synthetic light fields with a known disparity (for benches, studies and the CLI demo).
//!
//! `L(c, i, j, k, l) = g_c · T(i − ci − D·(k − kc), j − cj − D·(l − lc)) + noise`, with `T` an
//! analytic, smooth texture evaluated at the exact shifted positions (no interpolation), `(ci, cj)`
//! the spatial centre and `D` the disparity (px per view step). It is sharp at `S = D`.
use super::field::LightField;
use super::LightFieldError;

/// Analytic texture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Texture {
    /// Siemens-like star `0.5 + 0.4·sin(spokes·φ)·(1 − exp(−(r/r0)⁴))`: smooth; the envelope removes
    /// the centre, where the spoke frequency `spokes/(2πr)` would exceed the sampling limit (choose
    /// `r0 ≳ spokes/(2π·0.35)` px for band-limited samples).
    Star {
        /// Number of spoke periods.
        spokes: u32,
        /// Envelope radius (px).
        r0_px: f64,
    },
    /// Sum of `count` plane waves with random directions, phases and frequencies below
    /// `max_cycles_per_px` (band-limited noise texture), offset to stay positive.
    Sinusoids {
        /// Number of waves.
        count: usize,
        /// Highest spatial frequency (cycles/px, < 0.5).
        max_cycles_per_px: f64,
        /// Seed.
        seed: u64,
    },
}

/// SplitMix64 generator (deterministic, seedable).
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// Seeded generator.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Standard normal (Box–Muller).
    pub fn gaussian(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

struct Waves(Vec<(f64, f64, f64, f64)>);

impl Texture {
    fn prepare(&self) -> Waves {
        match *self {
            Texture::Star { .. } => Waves(Vec::new()),
            Texture::Sinusoids { count, max_cycles_per_px, seed } => {
                let mut rng = SplitMix64::new(seed);
                let w = (0..count)
                    .map(|_| {
                        let th = rng.uniform() * std::f64::consts::TAU;
                        let f = max_cycles_per_px * (0.2 + 0.8 * rng.uniform()) * std::f64::consts::TAU;
                        let ph = rng.uniform() * std::f64::consts::TAU;
                        let amp = 0.4 / (count as f64).sqrt();
                        (f * th.cos(), f * th.sin(), ph, amp)
                    })
                    .collect();
                Waves(w)
            }
        }
    }
    fn eval(&self, waves: &Waves, x: f64, y: f64) -> f64 {
        match *self {
            Texture::Star { spokes, r0_px } => {
                let r2 = x * x + y * y;
                let phi = y.atan2(x);
                0.5 + 0.4 * (spokes as f64 * phi).sin() * (1.0 - (-(r2 * r2) / r0_px.powi(4)).exp())
            }
            Texture::Sinusoids { .. } => {
                0.5 + waves.0.iter().map(|(kx, ky, ph, a)| a * (kx * x + ky * y + ph).sin()).sum::<f64>()
            }
        }
    }
}

/// A light field `n_spatial² × n_angular²` with `channels` channels (channel `c` has gain
/// `1 − 0.2·c`), disparity `disparity_px` and additive Gaussian noise of standard deviation
/// `noise_sigma` (absolute; the texture spans about 0.1..0.9).
pub fn light_field_with_disparity(
    n_spatial: usize,
    n_angular: usize,
    channels: usize,
    disparity_px: f64,
    texture: Texture,
    noise_sigma: f64,
    seed: u64,
) -> Result<LightField, LightFieldError> {
    let waves = texture.prepare();
    let kc = (n_angular as f64 - 1.0) / 2.0;
    let ci = (n_spatial as f64 - 1.0) / 2.0;
    let mut rng = SplitMix64::new(seed ^ 0x5EED);
    // Texture evaluated once per (i, j, k, l), shared by the channels.
    let mut base = Vec::with_capacity(n_spatial * n_spatial * n_angular * n_angular);
    for l in 0..n_angular {
        for k in 0..n_angular {
            for j in 0..n_spatial {
                for i in 0..n_spatial {
                    let x = i as f64 - ci - disparity_px * (k as f64 - kc);
                    let y = j as f64 - ci - disparity_px * (l as f64 - kc);
                    base.push(texture.eval(&waves, x, y));
                }
            }
        }
    }
    let per = base.len();
    LightField::from_fn(n_spatial, n_spatial, n_angular, n_angular, channels, |c, i, j, k, l| {
        let idx = ((l * n_angular + k) * n_spatial + j) * n_spatial + i;
        debug_assert!(idx < per);
        let noise = if noise_sigma > 0.0 { noise_sigma * rng.gaussian() } else { 0.0 };
        ((1.0 - 0.2 * c as f64) * base[idx] + noise) as f32
    })
}
