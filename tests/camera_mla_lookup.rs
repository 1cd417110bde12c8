//! The branch-free microlens lookup of the vectorised microlens step (`camera::mla_lookup`) against
//! a brute-force nearest-centre search over every microlens, and the block microlens step of
//! hexagonal and 3-type arrays against the per-sample one.
mod common;

use common::lanes::assert_lane_is;
use common::rng::Lcg;
use common::{spc, SIRONAR};
use glam::DVec2;
use plenosim::camera::mla_lookup::MlaLookup;
use plenosim::camera::raygen::{sample_disc, sample_disc_lane, RayGenerator, SampleBlock};
use plenosim::camera::{FocusSetting, Lattice, MicrolensModel, Mla, Sensor};
use plenosim::optics::batch::f64x::Block;
use plenosim::optics::batch::BLOCK;

fn array(lattice: Lattice, rotation_rad: f64, typed: bool) -> Mla {
    Mla {
        lattice,
        count_x: 13,
        count_y: 11,
        d_ml_mm: 0.25,
        diameter_mm: 0.25,
        f_m_mm: 1.3,
        thickness_mm: 0.1,
        n: 1.5,
        offset_mm: [0.031, -0.017],
        rotation_rad,
        tilt_rad: [0.0; 2],
        model: MicrolensModel::Thick,
        f_m_types_mm: typed.then_some([1.3, 1.45, 1.6]),
    }
}

/// Brute force: the nearest centre over an unbounded lattice (the array grown by three lenses on
/// every side, same formula), `None` when that nearest site is not a lens of the array.
fn brute_nearest(m: &Mla, x: f64, y: f64) -> Option<(u32, u32)> {
    let pad = 3i64;
    let mut best = (f64::INFINITY, 0i64, 0i64);
    for j in -pad..i64::from(m.count_y) + pad {
        for i in -pad..i64::from(m.count_x) + pad {
            let (cx, cy) = lattice_centre(m, i, j);
            let d2 = (cx - x).powi(2) + (cy - y).powi(2);
            if d2 < best.0 {
                best = (d2, i, j);
            }
        }
    }
    let (_, i, j) = best;
    (i >= 0 && j >= 0 && i < i64::from(m.count_x) && j < i64::from(m.count_y))
        .then_some((i as u32, j as u32))
}

/// Centre of lattice site (i, j) (any integers), from the lattice's definition in `Mla`'s docs:
/// rows d·√3/2 apart (hexagonal), odd rows shifted by d/2, centred on the array, rotated, offset.
fn lattice_centre(m: &Mla, i: i64, j: i64) -> (f64, f64) {
    let cx = 0.5 * (f64::from(m.count_x) - 1.0);
    let cy = 0.5 * (f64::from(m.count_y) - 1.0);
    let (lx, ly) = match m.lattice {
        Lattice::Rectangular => ((i as f64 - cx) * m.d_ml_mm, (cy - j as f64) * m.d_ml_mm),
        Lattice::Hexagonal => {
            let shift = if j.rem_euclid(2) == 1 { 0.5 } else { 0.0 };
            (
                (i as f64 - cx + shift) * m.d_ml_mm,
                (cy - j as f64) * m.d_ml_mm * 0.75f64.sqrt(),
            )
        }
    };
    let (s, c) = m.rotation_rad.sin_cos();
    (
        c * lx - s * ly + m.offset_mm[0],
        s * lx + c * ly + m.offset_mm[1],
    )
}

#[test]
fn lookup_agrees_with_brute_force_nearest_centre() {
    let mut rng = Lcg(0x05ee_d4e1);
    for lattice in [Lattice::Hexagonal, Lattice::Rectangular] {
        for rotation in [0.0, 0.21] {
            for typed in [false, true] {
                let m = array(lattice, rotation, typed);
                m.validate().unwrap();
                let lookup = MlaLookup::new(&m);
                let half = 0.5 * f64::from(m.count_x.max(m.count_y)) * m.d_ml_mm + 0.3;
                let (mut inside, mut outside) = (0, 0);
                for n in 0..20_000 {
                    let x = m.offset_mm[0] + (2.0 * rng.uniform() - 1.0) * half;
                    let y = m.offset_mm[1] + (2.0 * rng.uniform() - 1.0) * half;
                    let cell = if lookup.is_hexagonal() {
                        lookup.cell::<true>(x, y)
                    } else {
                        lookup.cell::<false>(x, y)
                    };
                    let fast = cell.found.then_some((cell.i as u32, cell.j as u32));
                    // bit for bit the scalar lookup everywhere (edges included)
                    assert_eq!(fast, m.nearest(x, y), "{lattice:?} {n}: ({x}, {y})");
                    match brute_nearest(&m, x, y) {
                        Some((i, j)) => {
                            inside += 1;
                            assert_eq!(fast, Some((i, j)), "{lattice:?} {n}: ({x}, {y})");
                            let (cx, cy) = lattice_centre(&m, i64::from(i), i64::from(j));
                            assert!(
                                (cell.cx_mm - cx).abs() < 1e-12 && (cell.cy_mm - cy).abs() < 1e-12
                            );
                            assert_eq!(cell.lens_type as usize, m.lens_type(i, j));
                            if lookup.is_hexagonal() {
                                let two = lookup.hex_cell_two_rows(x, y);
                                assert_eq!(two, cell, "{n}: two rows ({x}, {y})");
                            }
                        }
                        None => {
                            outside += 1;
                            if lookup.is_hexagonal() {
                                // outside the cells the two-row lookup leaves it undecided
                                assert!(!lookup.hex_cell_two_rows(x, y).found);
                            }
                        }
                    }
                }
                assert!(inside > 10_000 && outside > 1_000, "{inside} {outside}");
            }
        }
    }
}

#[test]
fn lane_disc_map_matches_the_concentric_map_to_rounding() {
    let mut rng = Lcg(77);
    let mut worst: f64 = 0.0;
    for _ in 0..200_000 {
        let (u, v) = (rng.uniform(), rng.uniform());
        let (x, y) = sample_disc_lane(u, v);
        let want = sample_disc(DVec2::new(u, v));
        worst = worst.max((x - want.x).abs()).max((y - want.y).abs());
    }
    assert_eq!(sample_disc_lane(0.5, 0.5), (0.0, 0.0));
    println!("largest difference from sample_disc: {worst:e}");
    assert!(worst <= 4.0 * f64::EPSILON, "{worst:e}");
}

/// Hexagonal and 3-type arrays: the block step repeats the per-sample one bit for bit (rays,
/// weights, losses), thick and thin, rotated or not, on and off the array.
#[test]
#[allow(clippy::needless_range_loop)]
fn block_step_of_hexagonal_and_typed_arrays_matches_per_sample() {
    let base = spc(
        SIRONAR,
        FocusSetting::INFINITY,
        Some(5.6),
        Sensor::preset("paper-small").unwrap(),
        15,
    );
    let mut rng = Lcg(0xfeed);
    let half = 0.6 * f64::from(base.sensor.width_px) * base.sensor.s_px_mm;
    let mut alive = 0;
    for lattice in [Lattice::Hexagonal, Lattice::Rectangular] {
        for (model, rotation, typed) in [
            (MicrolensModel::Thick, 0.0, true),
            (MicrolensModel::Thick, 0.013, false),
            (MicrolensModel::Thin, 0.0, true),
            (MicrolensModel::Thin, -0.02, false),
        ] {
            let mut camera = base.clone();
            let m = &mut camera.mla.as_mut().unwrap().mla;
            m.lattice = lattice;
            m.model = model;
            m.rotation_rad = rotation;
            if typed {
                m.f_m_types_mm = Some([m.f_m_mm, 1.1 * m.f_m_mm, 1.2 * m.f_m_mm]);
            }
            let generator = RayGenerator::new(&camera);
            for round in 0..6 {
                let mut samples = SampleBlock::default();
                // some blocks wholly inside the array, some straddling its edge
                let spread = if round % 2 == 0 { 0.5 } else { 1.0 };
                for l in 0..BLOCK {
                    samples.x_mm[l] = (2.0 * rng.uniform() - 1.0) * half * spread;
                    samples.y_mm[l] = (2.0 * rng.uniform() - 1.0) * half * spread;
                    (samples.u[l], samples.v[l]) = (rng.uniform(), rng.uniform());
                }
                let mut block = Block::default();
                let mut weight = [f64::NAN; BLOCK];
                generator.to_main_lens_block(&samples, BLOCK, &mut block, &mut weight);
                for l in 0..BLOCK {
                    let xy = DVec2::new(samples.x_mm[l], samples.y_mm[l]);
                    let uv = DVec2::new(samples.u[l], samples.v[l]);
                    let tag = format!("{lattice:?} {model:?} typed {typed} lane {l}");
                    let want = generator.to_main_lens(xy, uv);
                    alive += usize::from(want.is_ok());
                    assert_lane_is(&block, &weight, l, &want, &tag);
                }
            }
        }
    }
    assert!(alive > 2_000, "{alive}");
}
