//! Deterministic sample streams: every (seed, pixel, sample) gets the same numbers in any tile order,
//! thread count or process, so renders are bit-identical, resumable and shardable.
//!
//! Samples are a 4-D Kronecker (R₄) low-discrepancy sequence — x_n = frac(n · (1/g, 1/g², 1/g³, 1/g⁴))
//! with g the positive root of g⁵ = g + 1 (Roberts 2018) — shifted per pixel by a hashed random offset
//! (Cranley–Patterson rotation). Dimensions: pixel position (2) and aperture position (2).
use glam::DVec2;

/// SplitMix64 finaliser: a well-mixed 64-bit hash.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Uniform f64 in [0, 1) from 53 hash bits.
#[inline]
fn unit(h: u64) -> f64 {
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// The R₄ generator's inverse powers.
const R4: [f64; 4] = {
    // g = 1.1673039782614187 (plastic-like constant for d = 4: g^5 = g + 1)
    let g = 1.167_303_978_261_418_7_f64;
    [
        1.0 / g,
        1.0 / (g * g),
        1.0 / (g * g * g),
        1.0 / (g * g * g * g),
    ]
};

/// Sample stream of one pixel.
#[derive(Debug, Clone, Copy)]
pub struct PixelSampler {
    shift: [f64; 4],
}

impl PixelSampler {
    /// The stream for `pixel_index` (row-major index on the sensor) under `seed`.
    pub fn new(seed: u64, pixel_index: u64) -> Self {
        let base = mix64(seed ^ mix64(pixel_index));
        let mut shift = [0.0; 4];
        for (d, s) in shift.iter_mut().enumerate() {
            *s = unit(mix64(base.wrapping_add(d as u64 + 1)));
        }
        Self { shift }
    }

    /// Sample `n`: (position on the pixel, position on the aperture), both in [0, 1)².
    #[inline]
    pub fn sample(&self, n: u64) -> (DVec2, DVec2) {
        let nf = n as f64;
        let v: [f64; 4] = std::array::from_fn(|d| (self.shift[d] + nf * R4[d]).fract());
        (DVec2::new(v[0], v[1]), DVec2::new(v[2], v[3]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generator_is_the_root_of_g5_eq_g_plus_1() {
        let g = 1.0 / R4[0];
        assert!((g.powi(5) - g - 1.0).abs() < 1e-12);
    }

    #[test]
    fn samples_are_stratified_better_than_random() {
        // 256 samples: every 4 × 4 cell of the pixel square gets between 8 and 24 samples
        // (a uniform random set would often leave cells far outside that range).
        let s = PixelSampler::new(7, 12345);
        let mut cells = [0u32; 16];
        let mut sum = [0.0f64; 4];
        for n in 0..256 {
            let (p, a) = s.sample(n);
            cells[(p.x * 4.0) as usize + 4 * (p.y * 4.0) as usize] += 1;
            for (acc, v) in sum.iter_mut().zip([p.x, p.y, a.x, a.y]) {
                *acc += v;
            }
        }
        assert!(cells.iter().all(|&c| (8..=24).contains(&c)), "{cells:?}");
        for m in sum {
            assert!((m / 256.0 - 0.5).abs() < 0.02, "mean {}", m / 256.0);
        }
    }

    #[test]
    fn streams_differ_between_pixels_and_seeds() {
        let a = PixelSampler::new(1, 0).sample(0);
        assert_ne!(a, PixelSampler::new(1, 1).sample(0));
        assert_ne!(a, PixelSampler::new(2, 0).sample(0));
        assert_eq!(a, PixelSampler::new(1, 0).sample(0));
    }
}
