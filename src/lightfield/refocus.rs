//! Shift-and-sum refocusing (paper Sec. 2.3, Eq. 4–5).
//!
//! `E_S(i, j) = mean_{k,l} L(i + S·(k − kc), j + S·(l − lc), k, l)` (see the module docs of
//! [`crate::lightfield`] for the sign). Two methods:
//! - [`RefocusMethod::Bilinear`]: each view is resampled with bilinear interpolation. Samples that
//!   fall outside a view are dropped and every pixel is divided by the number of views that
//!   covered it (per-pixel weight), so edges are not darkened. Fast, but bilinear interpolation
//!   low-passes by an amount that depends on the fractional shift, which biases focus measures
//!   toward shifts where the outer views move by whole pixels.
//! - [`RefocusMethod::PhaseShift`] (default): each view is shifted exactly (for band-limited
//!   content) by a linear phase in the Fourier domain. The views are padded to an odd
//!   3-5-7-smooth size with a raised-cosine blend that makes their periodic extension continuous
//!   (no jump at the wrap-around), their half spectra are computed once per light field, and one
//!   refocus is a phase-weighted sum of spectra followed by one inverse FFT per channel. Pixels
//!   within [`valid_border_px`] of the edge contain wrapped padding; focus measures crop them.
//!
//! Both methods are linear in the light field. At `S = 0` both return the plain mean of the views,
//! summed in storage order (`l` outer, `k` inner) and divided by the view count, bit for bit.
use super::field::LightField;
use super::image::PlanarImage;
use super::LightFieldError;
use rayon::prelude::*;
use rustfft::{num_complex::Complex, Fft, FftPlanner};
use std::sync::Arc;

/// Refocusing method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RefocusMethod {
    /// Bilinear shift-and-sum with per-pixel weight normalisation.
    Bilinear,
    /// Fourier phase-shift shift-and-sum (sub-pixel shift as a linear phase). The default.
    #[default]
    PhaseShift,
}

impl RefocusMethod {
    /// All methods, for studies.
    pub const ALL: [RefocusMethod; 2] = [RefocusMethod::Bilinear, RefocusMethod::PhaseShift];
    /// Short name (`bilinear`, `phase-shift`).
    pub fn name(self) -> &'static str {
        match self {
            RefocusMethod::Bilinear => "bilinear",
            RefocusMethod::PhaseShift => "phase-shift",
        }
    }
}

impl std::str::FromStr for RefocusMethod {
    type Err = LightFieldError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "bilinear" => Ok(RefocusMethod::Bilinear),
            "phase-shift" | "phase" | "fft" => Ok(RefocusMethod::PhaseShift),
            _ => Err(LightFieldError::param(
                "method",
                format!("`{s}` is not one of bilinear, phase-shift"),
            )),
        }
    }
}

impl std::fmt::Display for RefocusMethod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Width in pixels of the border, on each side, that some view cannot cover when refocusing at any
/// shift with `|S| ≤ max_abs_shift_px` (plus one pixel for interpolation). Inside it, every view
/// contributes to every pixel with either method.
pub fn valid_border_px(lf: &LightField, max_abs_shift_px: f64) -> usize {
    let (kc, lc) = lf.centre_view();
    let reach = max_abs_shift_px.abs() * kc.max(lc) as f64;
    (reach - 1e-9).ceil().max(0.0) as usize + 1
}

/// Refocuses `lf` at shift `shift_px` with `method` (builds a [`Refocuser`]; reuse one for many shifts).
pub fn refocus(
    lf: &LightField,
    shift_px: f64,
    method: RefocusMethod,
) -> Result<PlanarImage, LightFieldError> {
    Refocuser::new(lf, method).refocus(shift_px)
}

/// A light field prepared for repeated refocusing (the phase-shift method caches the view spectra).
pub struct Refocuser<'a> {
    lf: &'a LightField,
    method: RefocusMethod,
    spectrum: Option<Spectrum>,
}

impl<'a> Refocuser<'a> {
    /// Prepares `lf` for `method` (for the phase-shift method: pads and transforms every view once).
    pub fn new(lf: &'a LightField, method: RefocusMethod) -> Self {
        let spectrum = match method {
            RefocusMethod::PhaseShift => Some(Spectrum::new(lf)),
            RefocusMethod::Bilinear => None,
        };
        Self {
            lf,
            method,
            spectrum,
        }
    }

    /// The method.
    pub fn method(&self) -> RefocusMethod {
        self.method
    }

    /// The light field.
    pub fn light_field(&self) -> &LightField {
        self.lf
    }

    /// Refocused image (`n_i × n_j`, same channels as the light field) at shift `shift_px`.
    pub fn refocus(&self, shift_px: f64) -> Result<PlanarImage, LightFieldError> {
        if !shift_px.is_finite() {
            return Err(LightFieldError::param(
                "shift",
                format!("{shift_px} is not finite"),
            ));
        }
        let lf = self.lf;
        let (kc, lc) = lf.centre_view();
        let (ni, nj, _, _, _) = lf.dims();
        let reach = kc.max(lc) as f64;
        if shift_px.abs() * reach >= ni.min(nj) as f64 {
            return Err(LightFieldError::param(
                "shift",
                format!(
                    "|{shift_px}| px moves the outer views by at least the view size ({ni}×{nj} px); keep |S| < {:.3}",
                    ni.min(nj) as f64 / reach
                ),
            ));
        }
        match (&self.spectrum, shift_px == 0.0) {
            (Some(spec), false) => Ok(spec.refocus(lf, shift_px)),
            _ => Ok(bilinear(lf, shift_px)),
        }
    }
}

// LightField fields are private to `field`; use accessors through a tiny shim.
trait Dims {
    fn dims(&self) -> (usize, usize, usize, usize, usize);
}
impl Dims for LightField {
    fn dims(&self) -> (usize, usize, usize, usize, usize) {
        (
            self.n_i(),
            self.n_j(),
            self.n_k(),
            self.n_l(),
            self.channels(),
        )
    }
}

/// Valid index range `[lo, hi]` of output pixels whose sample `x + s` lies in `[0, n − 1]`.
fn valid_range(n: usize, s: f64) -> Option<(usize, usize)> {
    let lo = (-s).ceil().max(0.0);
    let hi = ((n - 1) as f64 - s).floor().min((n - 1) as f64);
    if hi < lo {
        None
    } else {
        Some((lo as usize, hi as usize))
    }
}

fn bilinear(lf: &LightField, s: f64) -> PlanarImage {
    let (ni, nj, nk, nl, nc) = lf.dims();
    let (kc, lc) = lf.centre_view();
    let sx: Vec<f64> = (0..nk).map(|k| s * (k as f64 - kc as f64)).collect();
    let sy: Vec<f64> = (0..nl).map(|l| s * (l as f64 - lc as f64)).collect();
    let rx: Vec<Option<(usize, usize)>> = sx.iter().map(|&v| valid_range(ni, v)).collect();
    let ry: Vec<Option<(usize, usize)>> = sy.iter().map(|&v| valid_range(nj, v)).collect();
    let count = |r: &[Option<(usize, usize)>], n: usize| {
        let mut c = vec![0u32; n];
        for (lo, hi) in r.iter().flatten() {
            c[*lo..=*hi].iter_mut().for_each(|v| *v += 1);
        }
        c
    };
    let cx = count(&rx, ni);
    let cy = count(&ry, nj);
    let geo = Geometry {
        sx: &sx,
        sy: &sy,
        rx: &rx,
        ry: &ry,
        cx: &cx,
        cy: &cy,
    };
    const ROWS: usize = 16;
    let mut out = vec![0.0f32; nc * nj * ni];
    out.par_chunks_mut(ni * nj)
        .enumerate()
        .for_each(|(c, plane_out)| {
            plane_out
                .par_chunks_mut(ni * ROWS)
                .enumerate()
                .for_each(|(blk, acc)| bilinear_rows(lf, &geo, c, blk * ROWS, acc));
        });
    PlanarImage {
        width: ni,
        height: nj,
        channels: nc,
        data: out,
    }
}

/// Per-view shifts, valid output ranges and per-pixel view counts of one bilinear refocus.
struct Geometry<'g> {
    sx: &'g [f64],
    sy: &'g [f64],
    rx: &'g [Option<(usize, usize)>],
    ry: &'g [Option<(usize, usize)>],
    cx: &'g [u32],
    cy: &'g [u32],
}

/// Bilinear shift-and-sum of rows `j0..j0 + acc.len() / n_i` of channel `c` into `acc`, then the
/// per-pixel normalisation. The inner loops are plain slice zips that LLVM vectorises; the
/// crate is compiled for baseline x86-64 (SSE2, 4 lanes) because CI machines differ, so the
/// function is also cloned for AVX2 and AVX-512 (8 / 16 lanes) and the clone is picked at run
/// time by `multiversion`, with the baseline build as the portable fallback. No clone contracts
/// `a·b + c` into an FMA (Rust never does without fast-math), so every clone returns the same bits.
// Named lifetime: multiversion 0.8 cannot expand an elided one (`'_`) in the arguments.
#[allow(clippy::needless_lifetimes)]
// widest first: multiversion takes the first listed target the CPU supports
#[multiversion::multiversion(targets(
    "x86_64+avx512f+avx512vl+avx512dq+avx2+fma",
    "x86_64+avx2+fma"
))]
fn bilinear_rows<'g>(lf: &LightField, geo: &Geometry<'g>, c: usize, j0: usize, acc: &mut [f32]) {
    let (ni, _, nk, nl, _) = lf.dims();
    let rows = acc.len() / ni;
    for l in 0..nl {
        let Some((jlo, jhi)) = geo.ry[l] else {
            continue;
        };
        // Output rows of this block that view row l covers.
        let (rlo, rhi) = (jlo.max(j0), jhi.min(j0 + rows - 1));
        if rlo > rhi {
            continue;
        }
        let y0 = geo.sy[l].floor();
        let fy = (geo.sy[l] - y0) as f32;
        let dy = y0 as isize;
        for k in 0..nk {
            let Some((ilo, ihi)) = geo.rx[k] else {
                continue;
            };
            let x0 = geo.sx[k].floor();
            let fx = (geo.sx[k] - x0) as f32;
            let dx = x0 as isize;
            let view = lf.view(c, k, l);
            let a = (ilo as isize + dx) as usize;
            let len = ihi + 1 - ilo;
            for j in rlo..=rhi {
                let r = j - j0;
                let ys = (j as isize + dy) as usize;
                let dst = &mut acc[r * ni + ilo..r * ni + ilo + len];
                let r0 = &view[ys * ni + a..ys * ni + a + len];
                match (fx > 0.0, fy > 0.0) {
                    (false, false) => dst.iter_mut().zip(r0).for_each(|(d, v)| *d += *v),
                    (true, false) => {
                        let r0b = &view[ys * ni + a + 1..ys * ni + a + 1 + len];
                        let (w0, w1) = (1.0 - fx, fx);
                        for ((d, p), q) in dst.iter_mut().zip(r0).zip(r0b) {
                            *d += w0 * *p + w1 * *q;
                        }
                    }
                    (false, true) => {
                        let r1 = &view[(ys + 1) * ni + a..(ys + 1) * ni + a + len];
                        let (w0, w1) = (1.0 - fy, fy);
                        for ((d, p), q) in dst.iter_mut().zip(r0).zip(r1) {
                            *d += w0 * *p + w1 * *q;
                        }
                    }
                    (true, true) => {
                        let r0b = &view[ys * ni + a + 1..ys * ni + a + 1 + len];
                        let r1 = &view[(ys + 1) * ni + a..(ys + 1) * ni + a + len];
                        let r1b = &view[(ys + 1) * ni + a + 1..(ys + 1) * ni + a + 1 + len];
                        let w00 = (1.0 - fx) * (1.0 - fy);
                        let w01 = fx * (1.0 - fy);
                        let w10 = (1.0 - fx) * fy;
                        let w11 = fx * fy;
                        for (((d, p), q), (u, v)) in
                            dst.iter_mut().zip(r0).zip(r0b).zip(r1.iter().zip(r1b))
                        {
                            *d += w00 * *p + w01 * *q + w10 * *u + w11 * *v;
                        }
                    }
                }
            }
        }
    }
    for (r, row) in acc.chunks_exact_mut(ni).enumerate() {
        let ny = geo.cy[j0 + r];
        for (v, &nx) in row.iter_mut().zip(geo.cx) {
            let n = ny * nx;
            *v = if n > 0 { *v / n as f32 } else { 0.0 };
        }
    }
}

/// Smallest odd 3-5-7-smooth integer ≥ `n`.
fn fft_size(n: usize) -> usize {
    let mut m = n.max(1) | 1;
    loop {
        let mut r = m;
        for p in [3, 5, 7] {
            while r % p == 0 {
                r /= p;
            }
        }
        if r == 1 {
            return m;
        }
        m += 2;
    }
}

/// Minimum padding (px) added to each view before the FFT.
const MIN_PAD_PX: usize = 12;

/// Half spectra of all padded views, stored transposed: for each (c, l, k) a block of `wh` rows
/// (horizontal frequency `fx = 0..wh`), each `h` values (vertical frequency `fy`), split re/im.
struct Spectrum {
    w: usize,
    h: usize,
    wh: usize,
    re: Vec<f32>,
    im: Vec<f32>,
    inv_w: Arc<dyn Fft<f32>>,
    inv_h: Arc<dyn Fft<f32>>,
}

fn transpose(src: &[Complex<f32>], rows: usize, cols: usize, dst: &mut [Complex<f32>]) {
    for r in 0..rows {
        for c in 0..cols {
            dst[c * rows + r] = src[r * cols + c];
        }
    }
}

impl Spectrum {
    fn new(lf: &LightField) -> Self {
        let (ni, nj, nk, nl, nc) = lf.dims();
        let w = fft_size(ni + MIN_PAD_PX);
        let h = fft_size(nj + MIN_PAD_PX);
        let wh = w.div_ceil(2);
        let mut planner = FftPlanner::<f32>::new();
        let fwd_w = planner.plan_fft_forward(w);
        let fwd_h = planner.plan_fft_forward(h);
        let inv_w = planner.plan_fft_inverse(w);
        let inv_h = planner.plan_fft_inverse(h);
        let block = wh * h;
        let nviews = nc * nl * nk;
        let mut re = vec![0.0f32; nviews * block];
        let mut im = vec![0.0f32; nviews * block];
        let blend = |n_pad: usize| -> Vec<f32> {
            (0..n_pad)
                .map(|p| {
                    let t = (p + 1) as f64 / (n_pad + 1) as f64;
                    (0.5 - 0.5 * (std::f64::consts::PI * t).cos()) as f32
                })
                .collect()
        };
        let bx = blend(w - ni);
        let by = blend(h - nj);
        re.par_chunks_mut(block)
            .zip(im.par_chunks_mut(block))
            .enumerate()
            .for_each(|(vi, (re_b, im_b))| {
                let c = vi / (nl * nk);
                let l = (vi / nk) % nl;
                let k = vi % nk;
                let view = lf.view(c, k, l);
                let mut buf = vec![Complex::new(0.0f32, 0.0); w * h];
                for y in 0..nj {
                    let row = &view[y * ni..(y + 1) * ni];
                    let dst = &mut buf[y * w..(y + 1) * w];
                    for x in 0..ni {
                        dst[x].re = row[x];
                    }
                    let (first, last) = (row[0], row[ni - 1]);
                    for (p, b) in bx.iter().enumerate() {
                        dst[ni + p].re = (1.0 - b) * last + b * first;
                    }
                }
                for (p, b) in by.iter().enumerate() {
                    for x in 0..w {
                        let (first, last) = (buf[x].re, buf[(nj - 1) * w + x].re);
                        buf[(nj + p) * w + x].re = (1.0 - b) * last + b * first;
                    }
                }
                fwd_w.process(&mut buf);
                let mut t = vec![Complex::new(0.0f32, 0.0); w * h];
                transpose(&buf, h, w, &mut t);
                fwd_h.process(&mut t);
                for (idx, z) in t[..block].iter().enumerate() {
                    re_b[idx] = z.re;
                    im_b[idx] = z.im;
                }
            });
        Self {
            w,
            h,
            wh,
            re,
            im,
            inv_w,
            inv_h,
        }
    }

    #[allow(clippy::needless_range_loop)] // k and l index several arrays at once
    fn refocus(&self, lf: &LightField, s: f64) -> PlanarImage {
        let (ni, nj, nk, nl, nc) = lf.dims();
        let (kc, lc) = lf.centre_view();
        let (w, h, wh) = (self.w, self.h, self.wh);
        let tau = 2.0 * std::f64::consts::PI;
        // out(x) = v(x + s)  ⇔  V(f)·exp(+2πi f s / N).
        let ex: Vec<Vec<(f32, f32)>> = (0..nk)
            .map(|k| {
                let sx = s * (k as f64 - kc as f64);
                (0..wh)
                    .map(|fx| {
                        let ph = tau * fx as f64 * sx / w as f64;
                        (ph.cos() as f32, ph.sin() as f32)
                    })
                    .collect()
            })
            .collect();
        let ey: Vec<(Vec<f32>, Vec<f32>)> = (0..nl)
            .map(|l| {
                let sy = s * (l as f64 - lc as f64);
                (0..h)
                    .map(|fy| {
                        let f = if fy <= h / 2 {
                            fy as f64
                        } else {
                            fy as f64 - h as f64
                        };
                        let ph = tau * f * sy / h as f64;
                        (ph.cos() as f32, ph.sin() as f32)
                    })
                    .unzip()
            })
            .collect();
        let block = wh * h;
        let nviews = nl * nk;
        let scale = 1.0 / (w as f32 * h as f32 * nviews as f32);
        let mut out = vec![0.0f32; nc * nj * ni];
        const FX_ROWS: usize = 8;
        out.chunks_mut(ni * nj)
            .enumerate()
            .for_each(|(c, plane_out)| {
                let mut acc_re = vec![0.0f32; block];
                let mut acc_im = vec![0.0f32; block];
                acc_re
                    .par_chunks_mut(h * FX_ROWS)
                    .zip(acc_im.par_chunks_mut(h * FX_ROWS))
                    .enumerate()
                    .for_each(|(blk, (ar, ai))| {
                        let p = PhaseSum {
                            re: &self.re,
                            im: &self.im,
                            ex: &ex,
                            ey: &ey,
                            nk,
                            nl,
                            h,
                        };
                        phase_rows(&p, c, blk * FX_ROWS, ar, ai)
                    });
                // Full transposed spectrum [fx][fy] from the half by Hermitian symmetry.
                let mut full = vec![Complex::new(0.0f32, 0.0); w * h];
                for fx in 0..wh {
                    for fy in 0..h {
                        full[fx * h + fy] = Complex::new(acc_re[fx * h + fy], acc_im[fx * h + fy]);
                    }
                }
                for fx in wh..w {
                    let sfx = w - fx;
                    for fy in 0..h {
                        let sfy = (h - fy) % h;
                        let z = full[sfx * h + sfy];
                        full[fx * h + fy] = z.conj();
                    }
                }
                self.inv_h.process(&mut full);
                let mut t = vec![Complex::new(0.0f32, 0.0); w * h];
                transpose(&full, w, h, &mut t);
                self.inv_w.process(&mut t);
                for y in 0..nj {
                    for x in 0..ni {
                        plane_out[y * ni + x] = t[y * w + x].re * scale;
                    }
                }
            });
        PlanarImage {
            width: ni,
            height: nj,
            channels: nc,
            data: out,
        }
    }
}

/// Inputs of [`phase_rows`]: the view spectra and the per-view phase ramps of one refocus.
struct PhaseSum<'p> {
    re: &'p [f32],
    im: &'p [f32],
    ex: &'p [Vec<(f32, f32)>],
    ey: &'p [(Vec<f32>, Vec<f32>)],
    nk: usize,
    nl: usize,
    h: usize,
}

/// Phase-weighted sum of the view spectra of channel `c` for the horizontal frequencies
/// `fx0..fx0 + ar.len() / h` into `(ar, ai)`. Multiversioned like [`bilinear_rows`] (baseline
/// build as the portable fallback, AVX2 / AVX-512 clones chosen at run time; same bits in all).
// Named lifetime: multiversion 0.8 cannot expand an elided one (`'_`) in the arguments.
#[allow(clippy::needless_lifetimes)]
// widest first: multiversion takes the first listed target the CPU supports
#[multiversion::multiversion(targets(
    "x86_64+avx512f+avx512vl+avx512dq+avx2+fma",
    "x86_64+avx2+fma"
))]
fn phase_rows<'p>(p: &PhaseSum<'p>, c: usize, fx0: usize, ar: &mut [f32], ai: &mut [f32]) {
    let (nk, nl, h) = (p.nk, p.nl, p.h);
    let block = p.ex.first().map_or(0, |e| e.len()) * h;
    let rows = ar.len() / h;
    // Σ_l ey_l[fy] · (Σ_k ex_k[fx] · S_kl[fx][fy]): the inner sum needs one complex
    // scalar per row, the outer one ramp multiply per l instead of per view.
    let mut tr = vec![0.0f32; rows * h];
    let mut ti = vec![0.0f32; rows * h];
    for l in 0..nl {
        tr.iter_mut().for_each(|v| *v = 0.0);
        ti.iter_mut().for_each(|v| *v = 0.0);
        for k in 0..nk {
            let base = ((c * nl + l) * nk + k) * block + fx0 * h;
            for r in 0..rows {
                let (wr, wi) = p.ex[k][fx0 + r];
                let sr = &p.re[base + r * h..base + (r + 1) * h];
                let si = &p.im[base + r * h..base + (r + 1) * h];
                let (ta, tb) = (&mut tr[r * h..(r + 1) * h], &mut ti[r * h..(r + 1) * h]);
                for (((a, b), x), y) in ta.iter_mut().zip(tb.iter_mut()).zip(sr).zip(si) {
                    *a += *x * wr - *y * wi;
                    *b += *x * wi + *y * wr;
                }
            }
        }
        let (eyr, eyi) = (&p.ey[l].0[..h], &p.ey[l].1[..h]);
        for r in 0..rows {
            let dr = &mut ar[r * h..(r + 1) * h];
            let di = &mut ai[r * h..(r + 1) * h];
            for ((((a, b), x), y), (er, ei)) in dr
                .iter_mut()
                .zip(di.iter_mut())
                .zip(&tr[r * h..(r + 1) * h])
                .zip(&ti[r * h..(r + 1) * h])
                .zip(eyr.iter().zip(eyi))
            {
                *a += *x * *er - *y * *ei;
                *b += *x * *ei + *y * *er;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn fft_sizes_are_odd_and_smooth() {
        assert_eq!(fft_size(141), 147);
        assert_eq!(fft_size(9), 9);
        assert_eq!(fft_size(16), 21);
    }
}
