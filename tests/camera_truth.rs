//! `camera truth`: the exact-ray shift against independent estimates (paraxial limit at a small
//! stop, and a meridional spherical-aberration estimate with paraxial microlenses).
mod common;

use plenosim::camera::truth::{
    camera_truth, camera_truth_sampled, distance_exact_mm, exact_shift_px, Estimator, Sampling,
    TruthOptions,
};
use plenosim::camera::Sensor;
use plenosim::experiments::setups::{build_setup, find_setup, BuiltSetup};
use plenosim::model::refocus;
use plenosim::optics::trace::{trace, Direction, Ray, TraceOutcome};

fn sironar() -> BuiltSetup {
    common::paper_setup("sironar", "paper", 129)
}

/// The Sironar SPC designed for `f_number` (the MLA matched to it, micro-images fill their cells).
fn sironar_at(f_number: f64) -> BuiltSetup {
    let mut spec = *find_setup("sironar").unwrap();
    spec.f_number = f_number;
    build_setup(
        &spec,
        &common::root().join("lenses"),
        Sensor::preset("paper").unwrap(),
        129,
    )
    .unwrap()
}

#[test]
fn sironar_at_its_focus_model_zero_exact_negative() {
    let b = sironar();
    let opts = TruthOptions {
        rays_across: 100,
        views: Some(5),
    };
    let t = camera_truth(&b.camera, Some(500.0), &[0.25], &opts).unwrap();
    assert!(t.s_model_px.abs() < 1e-9, "Eq. 6 at o_f: {}", t.s_model_px);
    // Under-corrected spherical aberration: the outer zones focus in front of the MLA, so the
    // point at o_f looks farther than o_f (S < 0), by a few hundredths of a pixel.
    assert!(
        (-0.035..-0.015).contains(&t.s_exact_px),
        "S_exact at o_f = {}",
        t.s_exact_px
    );
    // On axis the x and y views agree (rotational symmetry) up to the sub-point sampling.
    let p = &t.field[0];
    assert!(
        (p.s_x_px - p.s_y_px).abs() < 0.004,
        "{} {}",
        p.s_x_px,
        p.s_y_px
    );
    // The inverse: o_exact(S_exact(500)) = 500 mm.
    let o = distance_exact_mm(&b.camera, t.s_exact_px, 1e-4, &opts).unwrap();
    assert!((o - 500.0).abs() < 0.3, "o_exact = {o}");
}

#[test]
fn slow_aperture_approaches_eq6() {
    // Spherical aberration falls with the square of the aperture: the same lens at f/22 (the MLA
    // designed for it) must be paraxial to a few thousandths of a pixel, where f/5.6 is not.
    let fast = sironar();
    let slow = sironar_at(22.0);
    let opts = TruthOptions {
        rays_across: 100,
        views: Some(5),
    };
    for o in [420.0, 500.0, 650.0] {
        let m_fast = refocus::shift_px(&fast.params, o).unwrap();
        let m_slow = refocus::shift_px(&slow.params, o).unwrap();
        let e_fast = exact_shift_px(&fast.camera, Some(o), &opts).unwrap() - m_fast;
        let e_slow = exact_shift_px(&slow.camera, Some(o), &opts).unwrap() - m_slow;
        eprintln!("o = {o}: S_exact − Eq. 6 at f/5.6 {e_fast:+.5}, at f/22 {e_slow:+.5} px");
        assert!(
            e_slow.abs() < 0.015,
            "o = {o}: f/22 S_exact − Eq. 6 = {e_slow}"
        );
        assert!(
            e_slow.abs() < 0.7 * e_fast.abs(),
            "o = {o}: f/22 {e_slow}, f/5.6 {e_fast}"
        );
    }
}

/// An independent estimate: meridional rays only through the main lens (radial crossing r(ρ) of
/// the MLA front principal plane and radial slope u(ρ)), rotated over the pupil; each ray goes to
/// the view of a paraxial microlens (pixel offset f_m·(u − c/F)/s_px, c the microlens centre,
/// F = d − X); unweighted least squares over the fully lit 5 × 5 views.
fn meridional_estimate(b: &BuiltSetup, o_mm: f64, n: usize) -> f64 {
    let cam = &b.camera;
    let fo = &cam.first_order;
    let placed = cam.mla.unwrap();
    let mla = placed.mla;
    let z_f = placed.front_z_mm; // thick: front principal plane at the vertex
    let z_obj = fo.h_scene_z_mm - o_mm;
    let f_uv = z_f - fo.exit_pupil_z_mm;
    let r_ep = 1.25 * fo.entrance_pupil_radius_mm;
    // Radial table.
    let m = 4000;
    let table: Vec<Option<(f64, f64)>> = (0..=m)
        .map(|q| {
            let rho = r_ep * q as f64 / m as f64;
            let target = glam::DVec3::new(rho, 0.0, fo.entrance_pupil_z_mm);
            let p = glam::DVec3::new(0.0, 0.0, z_obj);
            match trace(&cam.state, Ray::new(p, target - p), Direction::Forward) {
                TraceOutcome::Passed(r) => {
                    let x = r.at(r.t_at_z(z_f).unwrap());
                    Some((x.x, r.direction.x / r.direction.z))
                }
                _ => None,
            }
        })
        .collect();
    let (mut acc_f, mut acc_x) = ([[0.0f64; 5]; 5], [[0.0f64; 5]; 5]);
    let cell = 2.0 * r_ep / n as f64;
    // The same spread of sub-points over one microlens cell as the truth (8 on a diagonal),
    // here as a translation e of the bundle at the MLA with slope change e/F.
    for sub in 0..32 {
        let ex = ((sub as f64 + 0.5) / 32.0 - 0.5) * mla.d_ml_mm;
        let ey = (((sub * 13) % 32) as f64 + 0.5) / 32.0 * mla.d_ml_mm - 0.5 * mla.d_ml_mm;
        for a in 0..n {
            for bb in 0..n {
                let (px, py) = (
                    -r_ep + (a as f64 + 0.5) * cell,
                    -r_ep + (bb as f64 + 0.5) * cell,
                );
                let rho = px.hypot(py);
                if rho > r_ep {
                    continue;
                }
                let q = rho / r_ep * m as f64;
                let q0 = (q.floor() as usize).min(m - 1);
                let (Some(t0), Some(t1)) = (table[q0], table[q0 + 1]) else {
                    continue;
                };
                let f = q - q0 as f64;
                let (r, u) = (t0.0 + f * (t1.0 - t0.0), t0.1 + f * (t1.1 - t0.1));
                let (cx, sy) = if rho > 0.0 {
                    (px / rho, py / rho)
                } else {
                    (1.0, 0.0)
                };
                let (x, y, ux) = (r * cx + ex, r * sy + ey, u * cx + ex / f_uv);
                let Some((i, j)) = mla.nearest(x, y) else {
                    continue;
                };
                let (c_x, _) = mla.centre_mm(i, j);
                let t = mla.f_m_mm * (ux - c_x / f_uv) / cam.sensor.s_px_mm;
                let k = t.round() as i64;
                let uy = u * sy + ey / f_uv;
                let (_, c_y) = mla.centre_mm(i, j);
                let tl = (mla.f_m_mm * (uy - c_y / f_uv) / cam.sensor.s_px_mm).round() as i64;
                if k.abs() > 2 || tl.abs() > 2 {
                    continue;
                }
                // Solid angle weight of an axial point: cos θ / r² (dA constant).
                let dz = fo.entrance_pupil_z_mm - z_obj;
                let r2 = dz * dz + rho * rho;
                let w = dz / r2.sqrt() / r2;
                acc_f[(k + 2) as usize][(tl + 2) as usize] += w;
                acc_x[(k + 2) as usize][(tl + 2) as usize] +=
                    w * (x - mla.offset_mm[0]) / mla.d_ml_mm;
            }
        }
    }
    // Unweighted least squares of the x centroid against k over the 25 views.
    let (mut sk, mut sc, mut skk, mut skc, mut nv) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for k in 0..5 {
        for l in 0..5 {
            let c = acc_x[k][l] / acc_f[k][l];
            let kk = k as f64 - 2.0;
            sk += kk;
            sc += c;
            skk += kk * kk;
            skc += kk * c;
            nv += 1.0;
        }
    }
    -(nv * skc - sk * sc) / (nv * skk - sk * sk)
}

/// S_exact (the sample centroid: displacement + microlens-sampling term) and the displacement at
/// two samplings, the second with twice the pupil rays per axis or four times the sub-points.
/// (The sampling term's second grid is 48 rays across, not 34: at f/22 a 34-ray grid puts about
/// 1/3 px between rays on the sensor and locks onto the pixel grid, off by up to 1.6·10⁻³ px where
/// 17, 24, 31, 36, 48 and 96 rays across agree to 2·10⁻⁴.)
fn two_samplings(b: &BuiltSetup, o: f64) -> ((f64, f64), (f64, f64)) {
    let at = |ra: u32, sub_points: usize, term: (u32, usize)| {
        let t = camera_truth_sampled(
            &b.camera,
            Some(o),
            &[],
            &TruthOptions {
                rays_across: ra,
                views: Some(5),
            },
            &Sampling {
                sub_points,
                estimator: Estimator::Sample,
                sampling_term: Some(term),
            },
        )
        .unwrap();
        (t.s_exact_px, t.field[0].s_displacement_px)
    };
    (at(50, 128, (24, 4096)), at(100, 256, (48, 8192)))
}

#[test]
fn truth_converges_when_sampling_doubles() {
    // The truth's own sampling error must sit well below the 0.002 px the budget names terms at:
    // doubling the pupil rays per axis, the sub-points and the sampling term's sub-points moves
    // the Sironar's (f/5.6, 500 mm) displacement by < 2·10⁻⁴ px and S_exact by < 5·10⁻⁴ px.
    // At f/22 (420 mm, microlens-sampling term −0.009 px) the displacement converges more
    // slowly with sub-points (measured 3.2·10⁻⁴ px; S_exact 5·10⁻⁵ px), so its bound is looser.
    for (b, o, tol_d, tol_s) in [
        (sironar(), 500.0, 2e-4, 5e-4),
        (sironar_at(22.0), 420.0, 5e-4, 5e-4),
    ] {
        let ((s1, d1), (s2, d2)) = two_samplings(&b, o);
        eprintln!("o = {o}: S_exact {s1:+.5} → {s2:+.5}, displacement {d1:+.5} → {d2:+.5}");
        assert!((d1 - d2).abs() < tol_d, "displacement {d1} vs {d2}");
        assert!((s1 - s2).abs() < tol_s, "S_exact {s1} vs {s2}");
    }
}

#[test]
fn ray_displacement_obeys_eq6_at_small_aperture() {
    // Paraxial limit: at f/22 the Sironar's spherical aberration (∝ aperture²) leaves the ray
    // bundles' displacement within 0.0015 px of Eq. 6 (measured −0.0001, −0.0006, −0.0010 px;
    // f/5.6: −0.025 px), an independent closed form the truth must meet.
    let slow = sironar_at(22.0);
    let opts = TruthOptions {
        rays_across: 100,
        views: Some(5),
    };
    let sampling = Sampling {
        estimator: Estimator::Displacement,
        sampling_term: None,
        ..Sampling::default()
    };
    for o in [420.0, 500.0, 650.0] {
        let t = camera_truth_sampled(&slow.camera, Some(o), &[], &opts, &sampling).unwrap();
        let e = t.s_exact_px - t.s_model_px;
        eprintln!(
            "f/22, o = {o}: displacement − Eq. 6 {e:+.5}, sampling term {:+.5}",
            t.field[0].sampling_term_px
        );
        assert!(e.abs() < 0.0015, "o = {o}: displacement − Eq. 6 = {e}");
    }
}

#[test]
fn sironar_exact_agrees_with_meridional_estimate() {
    let b = sironar();
    let opts = TruthOptions {
        rays_across: 120,
        views: Some(5),
    };
    for o in [500.0, 420.0, 650.0] {
        let exact = exact_shift_px(&b.camera, Some(o), &opts).unwrap();
        let est = meridional_estimate(&b, o, 120);
        let model = refocus::shift_px(&b.params, o).unwrap();
        eprintln!("o = {o}: S_exact {exact:.5}, meridional {est:.5}, Eq. 6 {model:.5}");
        assert!(
            (exact - est).abs() < 0.005,
            "o = {o}: S_exact {exact}, meridional estimate {est}, Eq. 6 {model}"
        );
    }
}

#[test]
fn cli_reports_model_exact_and_field_map() {
    let dir = std::env::temp_dir().join(format!("plenosim-truth-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cam = dir.join("sironar.toml");
    common::plenosim_ok(&[
        &"camera",
        &"design",
        &"--lens",
        &common::lens_path("rodenstock-sironar-n-100mm-f5.6"),
        &"--focus-mm",
        &"500",
        &"--f-number",
        &"5.6",
        &"--sensor",
        &"paper-small",
        &"--microlenses",
        &"43",
        &"-o",
        &cam,
    ]);
    let v = common::plenosim_json(&[
        &"camera",
        &"truth",
        &cam,
        &"--object-mm",
        &"600",
        &"--rays-across",
        &"40",
        &"--json",
    ]);
    let fields: Vec<f64> = v["field"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["field_fraction"].as_f64().unwrap())
        .collect();
    assert_eq!(fields, vec![0.0, 0.25, 0.5, 0.75]);
    let s_model = v["s_model_px"].as_f64().unwrap();
    let s_exact = v["s_exact_px"].as_f64().unwrap();
    assert!(s_model < 0.0 && (s_exact - s_model).abs() < 0.05, "{v}");
    let bad = common::plenosim(&[&"camera", &"truth", &cam, &"--object-mm", &"50"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("object_mm"));
    std::fs::remove_dir_all(&dir).ok();
}
