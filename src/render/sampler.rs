//! Deterministic sample streams: every (seed, pixel, sample) gets the same numbers in any tile order,
//! thread count or process, so renders are bit-identical, resumable and shardable.
//!
//! Samples are "padded" 2-D Sobol' points (as pbrt-v4's padded Sobol' sampler): the pixel position
//! and the aperture position each take the first two Sobol' dimensions, Owen-scrambled per pixel
//! with the hash-based nested uniform scramble of Burley (2020, "Practical Hash-based Owen
//! Scrambling") and with independently shuffled indices, which decorrelates the two pairs. Any
//! power-of-two prefix of a pixel's stream is a (0, m, 2)-net in each pair (one sample in every
//! elementary box of area 1/N) and each pixel's stream is an independent randomisation, so
//! estimates are unbiased.
//!
//! (Not a Kronecker R₄ sequence: its 1/g⁴ ≈ 7/13 and 1/g ≈ 6/7 give poor 1-D projections at the
//! 8–64 samples per pixel the experiments use.)
use glam::DVec2;

use crate::optics::batch::BLOCK;

/// SplitMix64 finaliser: a well-mixed 64-bit hash.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Direction numbers (32 bits) of Sobol' dimension 1, polynomial x + 1: v_0 = ½,
/// v_k = v_(k−1) ⊕ (v_(k−1) >> 1). (Dimension 0 is the van der Corput sequence: bit reversal.)
/// The textbook construction, kept as the tests' reference for [`sobol_dim1`].
#[cfg(test)]
const SOBOL_DIM1: [u32; 32] = {
    let mut v = [0u32; 32];
    v[0] = 1 << 31;
    let mut k = 1;
    while k < 32 {
        v[k] = v[k - 1] ^ (v[k - 1] >> 1);
        k += 1;
    }
    v
};

/// Bit j (from the least significant) of the result is the parity of the bits k ⊇ j of `index`
/// (k's binary digits include j's): the superset transform over the 5-bit bit positions, one
/// shift-mask-XOR step per position bit.
#[inline(always)]
fn superset_parity(index: u32) -> u32 {
    let mut a = index;
    a ^= (a >> 1) & 0x5555_5555;
    a ^= (a >> 2) & 0x3333_3333;
    a ^= (a >> 4) & 0x0F0F_0F0F;
    a ^= (a >> 8) & 0x00FF_00FF;
    a ^= (a >> 16) & 0x0000_FFFF;
    a
}

/// Sobol' dimension 1 of `index`, as 32 fraction bits. Its generator matrix is Pascal's triangle
/// mod 2 (fraction bit j of direction k is C(k, j) mod 2), and by Lucas's theorem C(k, j) is odd
/// iff j ⊆ k: so fraction bit j is [`superset_parity`] bit j, 2⁻⁽ʲ⁺¹⁾ being bit 31 − j. Ten
/// integer operations and no loads, so lane loops over it vectorise.
#[cfg(test)]
fn sobol_dim1(index: u32) -> u32 {
    superset_parity(index).reverse_bits()
}

/// Unscrambled 2-D Sobol' point `index` (dimensions 0 and 1), as 32 fraction bits each.
#[cfg(test)]
fn sobol_2d(index: u32) -> (u32, u32) {
    (index.reverse_bits(), sobol_dim1(index))
}

/// The scrambled, shuffled pair's fraction bits for seeds (shuffle, scramble x, scramble y).
/// Dimension 0 of index i is reverse(i), and its Owen scramble reverse(LK(reverse(reverse(i))))
/// = reverse(LK(i)); dimension 1 likewise scrambles to reverse(LK(superset_parity(i))).
#[inline(always)]
fn pair_bits(n: u32, (s0, s1, s2): (u32, u32, u32)) -> (u32, u32) {
    let index = owen_scramble(n, s0);
    let x = laine_karras(index, s1).reverse_bits();
    let y = laine_karras(superset_parity(index), s2).reverse_bits();
    (x, y)
}

/// Laine–Karras style hash: each output bit depends only on the same and lower input bits.
#[inline(always)]
fn laine_karras(mut x: u32, seed: u32) -> u32 {
    x = x.wrapping_add(seed);
    x ^= x.wrapping_mul(0x6c50_b47c);
    x ^= x.wrapping_mul(0xb82f_1e52);
    x ^= x.wrapping_mul(0xc7af_e638);
    x ^= x.wrapping_mul(0x8d22_f6e6);
    x
}

/// Nested uniform (Owen) scramble of a 32-bit fraction: each bit flipped by a hash of the bits above.
#[inline(always)]
fn owen_scramble(x: u32, seed: u32) -> u32 {
    laine_karras(x.reverse_bits(), seed).reverse_bits()
}

/// 32 fraction bits to [0, 1), centred in their 2⁻³² cell.
#[inline(always)]
fn to_unit(x: u32) -> f64 {
    (f64::from(x) + 0.5) * (1.0 / 4_294_967_296.0)
}

/// Sample stream of one pixel.
#[derive(Debug, Clone, Copy)]
pub struct PixelSampler {
    /// Seeds: per 2-D pair (pixel, aperture) an index shuffle and two coordinate scrambles.
    seeds: [u32; 6],
}

impl PixelSampler {
    /// The stream for `pixel_index` (row-major index on the sensor) under `seed`.
    pub fn new(seed: u64, pixel_index: u64) -> Self {
        let base = mix64(seed ^ mix64(pixel_index));
        let seeds = std::array::from_fn(|d| (mix64(base.wrapping_add(d as u64 + 1)) >> 32) as u32);
        Self { seeds }
    }

    /// One Owen-scrambled, index-shuffled 2-D Sobol' point from seeds `s`.
    #[inline]
    fn pair(n: u32, s: &[u32]) -> DVec2 {
        let (x, y) = pair_bits(n, (s[0], s[1], s[2]));
        DVec2::new(to_unit(x), to_unit(y))
    }

    /// Sample `n` (n < 2³²): (position on the pixel, position on the aperture), both in (0, 1)².
    #[inline]
    pub fn sample(&self, n: u64) -> (DVec2, DVec2) {
        let n = n as u32;
        (
            Self::pair(n, &self.seeds[0..3]),
            Self::pair(n, &self.seeds[3..6]),
        )
    }
}

/// Sample requests of one block, one lane per camera sample: the pixel stream's seeds and the
/// sample index. [`sample_block`] turns them into the numbers of [`PixelSampler::sample`].
#[derive(Debug, Clone)]
pub struct SampleRequests {
    seeds: [[u32; BLOCK]; 6],
    index: [u32; BLOCK],
}

impl Default for SampleRequests {
    fn default() -> Self {
        Self {
            seeds: [[0; BLOCK]; 6],
            index: [0; BLOCK],
        }
    }
}

impl SampleRequests {
    /// Lane `lane` asks for sample `n` (n < 2³²) of `sampler`'s stream.
    #[inline]
    pub fn set(&mut self, lane: usize, sampler: &PixelSampler, n: u64) {
        for (d, s) in sampler.seeds.iter().enumerate() {
            self.seeds[d][lane] = *s;
        }
        self.index[lane] = n as u32;
    }
}

/// [`PixelSampler::sample`] for every lane of `req`, bit for bit, as (pixel x, pixel y, aperture
/// u, aperture v). Integer lane arithmetic: 16 lanes per AVX-512 register.
#[multiversion::multiversion(targets(
    "x86_64+avx512f+avx512vl+avx512dq+avx512bw+avx2+fma",
    "x86_64+avx2+fma"
))]
// lanes index several structure-of-arrays fields at once
#[allow(clippy::needless_range_loop)]
pub fn sample_block(req: &SampleRequests, out: &mut [[f64; BLOCK]; 4]) {
    let s = &req.seeds;
    for l in 0..BLOCK {
        let n = req.index[l];
        let (px, py) = pair_bits(n, (s[0][l], s[1][l], s[2][l]));
        let (ax, ay) = pair_bits(n, (s[3][l], s[4][l], s[5][l]));
        out[0][l] = to_unit(px);
        out[1][l] = to_unit(py);
        out[2][l] = to_unit(ax);
        out[3][l] = to_unit(ay);
    }
}

/// Two more padded pairs per sample for diffraction, as (stop u, stop v, microlens u, microlens
/// v): Owen-scrambled, index-shuffled 2-D Sobol' points like the pixel and aperture pairs, with
/// seeds hashed from the lane's pixel seeds (so they depend on (seed, pixel, sample) only). Only
/// the pairs asked for (`pairs` = [stop, microlens]) are written. A block's lanes share their
/// pixel's seeds, so the hashed seeds are kept from lane to lane while the pixel stays (one scalar
/// pass); the points themselves are one lane loop per pair, vectorised like [`sample_block`].
// lanes index several structure-of-arrays fields at once
#[allow(clippy::needless_range_loop)]
pub fn diffraction_block(req: &SampleRequests, pairs: [bool; 2], out: &mut [[f64; BLOCK]; 4]) {
    const SALTS: [u64; 2] = [0xD1F0_5709_u64 << 32, 0xD1F0_3A1A_u64 << 32];
    let s = &req.seeds;
    let derive = |x: u32, salt: u64| (mix64(u64::from(x) ^ salt) >> 32) as u32;
    let mut last: Option<(u32, u32, u32)> = None;
    let mut derived = [(0u32, 0u32, 0u32); 2];
    // per pair: the derived (shuffle, scramble x, scramble y) seeds of every lane
    let mut seeds = [[[0u32; BLOCK]; 3]; 2];
    for l in 0..BLOCK {
        let key = (s[0][l], s[1][l], s[2][l]);
        if last != Some(key) {
            for (d, salt) in derived.iter_mut().zip(SALTS) {
                *d = (
                    derive(key.0, salt),
                    derive(key.1, salt | 1),
                    derive(key.2, salt | 2),
                );
            }
            last = Some(key);
        }
        for pair in 0..2 {
            (seeds[pair][0][l], seeds[pair][1][l], seeds[pair][2][l]) = derived[pair];
        }
    }
    for pair in 0..2 {
        if pairs[pair] {
            let (xs, ys) = out.split_at_mut(2 * pair + 1);
            pair_block(&req.index, &seeds[pair], &mut xs[2 * pair], &mut ys[0]);
        }
    }
}

/// One padded pair for every lane: lane l's point `index[l]` of the stream with seeds
/// `(seeds[0][l], seeds[1][l], seeds[2][l])`, as [`PixelSampler`]'s pairs (same targets as
/// [`sample_block`]).
#[multiversion::multiversion(targets(
    "x86_64+avx512f+avx512vl+avx512dq+avx512bw+avx2+fma",
    "x86_64+avx2+fma"
))]
#[allow(clippy::needless_range_loop)]
fn pair_block(
    index: &[u32; BLOCK],
    seeds: &[[u32; BLOCK]; 3],
    x: &mut [f64; BLOCK],
    y: &mut [f64; BLOCK],
) {
    for l in 0..BLOCK {
        let (px, py) = pair_bits(index[l], (seeds[0][l], seeds[1][l], seeds[2][l]));
        x[l] = to_unit(px);
        y[l] = to_unit(py);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Dimension 1 (polynomial x + 1) has the closed form of Sobol's construction: its generator
    /// matrix is Pascal's triangle mod 2 (bit j of direction k is C(k, j) mod 2).
    #[test]
    fn dimension_one_is_pascal_mod_two() {
        for (k, &v) in SOBOL_DIM1.iter().enumerate() {
            let mut c = 1u64; // C(k, 0)
            for j in 0..=k {
                let bit = (v >> (31 - j)) & 1;
                assert_eq!(u64::from(bit), c % 2, "direction {k} bit {j}");
                c = c * (k - j) as u64 / (j + 1) as u64;
            }
        }
    }

    /// The bit-parallel generator against the textbook one: the XOR of the direction numbers of
    /// the index's set bits.
    #[test]
    fn dimension_one_matches_direction_numbers() {
        let mut h = 3u64;
        for i in (0..4096u32).chain((0..20_000).map(|_| {
            h = mix64(h);
            (h >> 32) as u32
        })) {
            let want = (0..32)
                .filter(|k| (i >> k) & 1 == 1)
                .fold(0u32, |y, k| y ^ SOBOL_DIM1[k]);
            assert_eq!(sobol_dim1(i), want, "index {i:#x}");
        }
    }

    /// Counts of `pts` (dims `d1`, `d2`) in every elementary box 2^-a × 2^-(m-t-a), for every a.
    /// The bit-parallel generator against the matrix form, bit by bit: by Lucas's theorem C(k, j) is odd iff the
    /// bits of j are a subset of those of k, so output bit j is the parity of the index bits k ⊇ j.
    #[test]
    fn dimension_one_matches_the_generator_matrix() {
        let mut h = 1u64;
        for _ in 0..20_000 {
            h = mix64(h);
            let index = (h >> 32) as u32;
            let mut want = 0u32;
            for j in 0..32u32 {
                let parity = (0..32u32)
                    .filter(|&k| (index >> k) & 1 == 1 && k & j == j)
                    .count()
                    % 2;
                want |= (parity as u32) << (31 - j);
            }
            assert_eq!(sobol_2d(index).1, want, "index {index:#x}");
        }
    }

    fn is_net(pts: &[[f64; 4]], d1: usize, d2: usize, m: u32, t: u32) -> bool {
        (0..=m - t).all(|a| {
            let (nx, ny) = (1usize << a, 1usize << (m - t - a));
            let mut cells = vec![0u32; nx * ny];
            for p in pts {
                cells[(p[d1] * nx as f64) as usize + nx * (p[d2] * ny as f64) as usize] += 1;
            }
            cells.iter().all(|&c| c == 1 << t)
        })
    }

    /// Every power-of-two prefix of a pixel's (scrambled, shuffled) stream is stratified: one
    /// sample in each 1/N interval of every dimension; the pixel dimensions form a (0, m, 2)-net
    /// (one sample in every elementary box of area 1/N), and so do the aperture dimensions.
    #[test]
    fn prefixes_are_stratified_nets() {
        for pixel in [0u64, 7, 123_456] {
            let s = PixelSampler::new(42, pixel);
            for m in [3u32, 6, 8] {
                let n = 1usize << m;
                let pts: Vec<[f64; 4]> = (0..n as u64)
                    .map(|k| {
                        let (p, a) = s.sample(k);
                        [p.x, p.y, a.x, a.y]
                    })
                    .collect();
                for d in 0..4 {
                    let mut cells = vec![0u32; n];
                    for p in &pts {
                        cells[(p[d] * n as f64) as usize] += 1;
                    }
                    assert!(cells.iter().all(|&c| c == 1), "pixel {pixel} m {m} dim {d}");
                }
                assert!(is_net(&pts, 0, 1, m, 0), "pixel {pixel} m {m}: pixel dims");
                assert!(
                    is_net(&pts, 2, 3, m, 1),
                    "pixel {pixel} m {m}: aperture dims"
                );
            }
        }
    }

    /// Scrambling randomises: over many pixels, the mean of sample 0 in every dimension is ½ to
    /// within 4 standard errors of a uniform variable.
    #[test]
    fn scrambled_first_samples_are_uniform() {
        let n = 4096;
        let mut sum = [0.0f64; 4];
        for pixel in 0..n {
            let (p, a) = PixelSampler::new(9, pixel).sample(0);
            for (acc, v) in sum.iter_mut().zip([p.x, p.y, a.x, a.y]) {
                *acc += v;
            }
        }
        let se = (1.0 / 12.0 / n as f64).sqrt();
        for m in sum {
            assert!(
                (m / n as f64 - 0.5).abs() < 4.0 * se,
                "mean {}",
                m / n as f64
            );
        }
    }

    /// The block form repeats the per-sample one bit for bit, over pixels, seeds and indices up
    /// to 2³².
    #[test]
    fn block_samples_match_per_sample_ones() {
        let mut h = 5u64;
        for _ in 0..20 {
            let mut req = SampleRequests::default();
            let mut want = Vec::new();
            for l in 0..BLOCK {
                h = mix64(h);
                let sampler = PixelSampler::new(h % 7, h >> 40);
                let n = if l % 3 == 0 {
                    (h >> 7) & 0xFFFF_FFFF
                } else {
                    (l % 64) as u64
                };
                req.set(l, &sampler, n);
                want.push(sampler.sample(n));
            }
            let mut out = [[0.0; BLOCK]; 4];
            sample_block(&req, &mut out);
            for (l, (p, a)) in want.iter().enumerate() {
                let got = [out[0][l], out[1][l], out[2][l], out[3][l]];
                assert_eq!(
                    got.map(f64::to_bits),
                    [p.x, p.y, a.x, a.y].map(f64::to_bits)
                );
            }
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
