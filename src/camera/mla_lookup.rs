//! Branch-free microlens lookup for lane loops: which microlens's cell holds an MLA-frame point, its
//! centre and its lens type, for the renderer's vectorised microlens step.
//!
//! [`MlaLookup::cell`] repeats [`Mla::nearest`], [`Mla::centre_mm`] and [`Mla::lens_type`]
//! operation for operation in f64 lanes (every value the same bits), without the early exits and
//! the candidate loop's branches, so LLVM vectorises a loop over it:
//! - rectangular lattice: one rounding per axis;
//! - hexagonal lattice: the four candidate rows `⌊cy − y / h⌋ − 1 … + 2` (h = d_ML · √3/2) that
//!   [`Mla::nearest`] tries, each with its nearest lens in the row, the first strictly nearest of
//!   the valid ones kept by selects; or ([`MlaLookup::hex_cell_two_rows`]) only the middle two,
//!   which decide every point inside the array's cells, the four rows left for points outside;
//! - lens type (multi-focus arrays) from the cell's indices as exact small integers in f64:
//!   `x − 3 ⌊x / 3⌋` with x = i + j (rectangular) or q − r in axial coordinates (hexagonal), as
//!   [`Mla::lens_type`]'s `rem_euclid(3)`.
use super::mla::{Lattice, Mla};
use crate::optics::batch::f64x::sel;

/// The cell of one lane's point: whether a microlens holds it and, if so, that lens's indices,
/// centre (MLA frame, mm) and type. When `found` is false the other fields are finite but
/// meaningless (indices 0).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LaneCell {
    /// A microlens of the array holds the point.
    pub found: bool,
    /// Column index i (an integer in f64).
    pub i: f64,
    /// Row index j (an integer in f64).
    pub j: f64,
    /// Centre x of the lens, mm.
    pub cx_mm: f64,
    /// Centre y of the lens, mm.
    pub cy_mm: f64,
    /// Lens type 0, 1 or 2 (as f64; 0 for a single-focus array).
    pub lens_type: f64,
}

/// Per-array constants of [`MlaLookup::cell`], each the value [`Mla`]'s scalar methods compute.
#[derive(Debug, Clone, Copy)]
pub struct MlaLookup {
    hex: bool,
    typed: bool,
    offset: (f64, f64),
    /// (sin, cos) of the lattice rotation as `Mla` takes it (exactly (0, 1) when unrotated).
    rot: (f64, f64),
    count: (f64, f64),
    centre_index: (f64, f64),
    d_ml: f64,
    /// 1 / d_ML, as the rectangular [`Mla::nearest`] takes it.
    inv_d_ml: f64,
    /// Hexagonal row spacing d_ML · √3 / 2, as [`Mla::nearest`] computes it.
    row_h: f64,
}

/// 0 for an even integer `j`, 0.5 for an odd one (exact for integers below 2⁵²; for a negative
/// odd `j` also 0.5, where `(j as u64) % 2` would saturate, but such rows are never valid).
#[inline(always)]
fn half_parity(j: f64) -> f64 {
    let h = 0.5 * j;
    h - h.floor()
}

/// `x.rem_euclid(3)` for an integer `x` in f64 (|x| < 2⁵⁰: the quotient rounds no further than a
/// third away from an integer, so the floor is exact).
#[inline(always)]
fn mod3(x: f64) -> f64 {
    x - 3.0 * (x / 3.0).floor()
}

impl MlaLookup {
    /// The constants for `mla` (any lattice, rotation and offset; the array's tilt is the caller's:
    /// the point must be in the array's local frame).
    pub fn new(mla: &Mla) -> Self {
        let rot = if mla.rotation_rad == 0.0 {
            (0.0, 1.0)
        } else {
            mla.rotation_rad.sin_cos()
        };
        Self {
            hex: mla.lattice == Lattice::Hexagonal,
            typed: mla.f_m_types_mm.is_some(),
            offset: (mla.offset_mm[0], mla.offset_mm[1]),
            rot,
            count: (f64::from(mla.count_x), f64::from(mla.count_y)),
            centre_index: (
                0.5 * (f64::from(mla.count_x) - 1.0),
                0.5 * (f64::from(mla.count_y) - 1.0),
            ),
            d_ml: mla.d_ml_mm,
            inv_d_ml: 1.0 / mla.d_ml_mm,
            row_h: mla.d_ml_mm * 3f64.sqrt() / 2.0,
        }
    }

    /// True for a hexagonal lattice.
    pub fn is_hexagonal(&self) -> bool {
        self.hex
    }

    /// True for a multi-focus (3-type) array.
    pub fn is_typed(&self) -> bool {
        self.typed
    }

    /// The cell holding MLA-frame point (x, y) mm: the same lens as [`Mla::nearest`], its centre
    /// as [`Mla::centre_mm`] and its type as [`Mla::lens_type`], bit for bit. `HEX` must say
    /// whether the lattice is hexagonal ([`is_hexagonal`](Self::is_hexagonal)): a constant, so a
    /// lane loop over this has no branch to keep it from vectorising.
    #[inline(always)]
    pub fn cell<const HEX: bool>(&self, x_mm: f64, y_mm: f64) -> LaneCell {
        debug_assert_eq!(HEX, self.hex);
        let (lx, ly) = self.lattice_frame(x_mm, y_mm);
        let (cxi, cyi) = self.centre_index;
        let (found, i, j, gx, gy) = if HEX {
            self.hex_candidates(lx, ly)
        } else {
            let i = (lx * self.inv_d_ml + cxi).round();
            let j = (cyi - ly * self.inv_d_ml).round();
            let found = i >= 0.0 && j >= 0.0 && i < self.count.0 && j < self.count.1;
            let (i, j) = (sel(found, i, 0.0), sel(found, j, 0.0));
            // Mla::lattice_mm(i, j)
            (found, i, j, (i - cxi) * self.d_ml, (cyi - j) * self.d_ml)
        };
        self.finish::<HEX>(found, i, j, gx, gy)
    }

    /// A hexagonal array's cell from the two rows `⌊cy − y / h⌋` and the next, which hold the
    /// nearest site of the unbounded lattice (a site two rows away is at least h ≈ 0.87 d_ML off
    /// vertically, the nearest one within d_ML / √3 ≈ 0.58 d_ML): when that site is a lens of the
    /// array (`found`), it is the lens [`cell`](Self::cell) (and so [`Mla::nearest`]) picks among
    /// its four rows, bit for bit, at half the work. When it is not (`found` false: the point lies
    /// outside the array's cells), the answer is undecided, not "none": [`Mla::nearest`] may still
    /// pick an edge lens from another row, so the caller must ask [`cell`](Self::cell).
    #[inline(always)]
    pub fn hex_cell_two_rows(&self, x_mm: f64, y_mm: f64) -> LaneCell {
        debug_assert!(self.hex);
        let (lx, ly) = self.lattice_frame(x_mm, y_mm);
        let (cxi, cyi) = self.centre_index;
        let j0 = (cyi - ly / self.row_h).floor();
        let col = lx / self.d_ml + cxi;
        let row = |j: f64| {
            let shift = half_parity(j);
            let i = (col - shift).round();
            let px = (i - cxi + shift) * self.d_ml;
            let py = (cyi - j) * self.d_ml * 3f64.sqrt() / 2.0;
            let d2 = (px - lx) * (px - lx) + (py - ly) * (py - ly);
            (i, j, px, py, d2)
        };
        let (a, b) = (row(j0), row(j0 + 1.0));
        // ties go to the first row, as in Mla::nearest
        let second = b.4 < a.4;
        let (i, j, gx, gy) = (
            sel(second, b.0, a.0),
            sel(second, b.1, a.1),
            sel(second, b.2, a.2),
            sel(second, b.3, a.3),
        );
        let found = j >= 0.0 && j < self.count.1 && i >= 0.0 && i < self.count.0;
        self.finish::<true>(found, i, j, gx, gy)
    }

    /// MLA-frame point → lattice coordinates: offset and rotation undone (Mla::nearest).
    #[inline(always)]
    fn lattice_frame(&self, x_mm: f64, y_mm: f64) -> (f64, f64) {
        let (s, c) = self.rot;
        let (dx, dy) = (x_mm - self.offset.0, y_mm - self.offset.1);
        (c * dx + s * dy, -s * dx + c * dy)
    }

    /// The cell of lens (i, j) at lattice coordinates (gx, gy): its centre rotated and offset
    /// (Mla::rotate_and_offset) and its type.
    #[inline(always)]
    fn finish<const HEX: bool>(&self, found: bool, i: f64, j: f64, gx: f64, gy: f64) -> LaneCell {
        let (s, c) = self.rot;
        let (cx_mm, cy_mm) = (
            c * gx - s * gy + self.offset.0,
            s * gx + c * gy + self.offset.1,
        );
        // computed for single-focus arrays too and selected away (no branch in the lane loop)
        let t = if HEX {
            // (i − (j − (j & 1)) / 2) − j
            let q = i - (j - 2.0 * half_parity(j)) * 0.5;
            mod3(q - j)
        } else {
            mod3(i + j)
        };
        let lens_type = sel(self.typed, t, 0.0);
        LaneCell {
            found,
            i,
            j,
            cx_mm,
            cy_mm,
            lens_type,
        }
    }

    /// The hexagonal [`Mla::nearest`] on lattice coordinates (lx, ly): (found, i, j, and the
    /// lens's lattice coordinates before rotation and offset, as `Mla::lattice_mm`).
    #[inline(always)]
    fn hex_candidates(&self, lx: f64, ly: f64) -> (bool, f64, f64, f64, f64) {
        let (cxi, cyi) = self.centre_index;
        let j0 = (cyi - ly / self.row_h).floor();
        let col = lx / self.d_ml + cxi;
        let mut best = (false, 0.0, 0.0, 0.0, 0.0);
        let mut best_d2 = f64::INFINITY;
        for j in [j0 - 1.0, j0, j0 + 1.0, j0 + 2.0] {
            let shift = half_parity(j);
            let i = (col - shift).round();
            let valid = j >= 0.0 && j < self.count.1 && i >= 0.0 && i < self.count.0;
            // Mla::lattice_mm(i, j)
            let px = (i - cxi + shift) * self.d_ml;
            let py = (cyi - j) * self.d_ml * 3f64.sqrt() / 2.0;
            let d2 = (px - lx) * (px - lx) + (py - ly) * (py - ly);
            let take = valid && (!best.0 || d2 < best_d2);
            best_d2 = sel(take, d2, best_d2);
            best = (
                best.0 | take,
                sel(take, i, best.1),
                sel(take, j, best.2),
                sel(take, px, best.3),
                sel(take, py, best.4),
            );
        }
        best
    }

    /// [`cell`](Self::cell) as the scalar methods' types: `Some((i, j))` as [`Mla::nearest`].
    pub fn nearest(&self, x_mm: f64, y_mm: f64) -> Option<(u32, u32)> {
        let c = if self.hex {
            self.cell::<true>(x_mm, y_mm)
        } else {
            self.cell::<false>(x_mm, y_mm)
        };
        c.found.then_some((c.i as u32, c.j as u32))
    }
}
