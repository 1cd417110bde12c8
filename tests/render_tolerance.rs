//! `--tolerance-px`: the planner of `plenosim::render::tolerance` on the Sironar-N SPC (f/5.6,
//! focus 500 mm, paper-small sensor, 43 microlenses, a star at 500 mm). Its choices are checked
//! against numbers computed here by other routes: the exact-ray truth of the thin and the thick
//! camera and of the lens resolved at the red and blue lines, called directly; the sampling-noise
//! law solved for spp by hand; a housing that blocks half the beam (a half-plane through the
//! axis: about half the rays) or misses it; and refusals below the truth's resolution and the
//! sampling noise of a fixed spp.
mod common;

use common::{plenosim, spc, stderr, write_sironar_spc, write_star_scene, SIRONAR};
use plenosim::camera::mla::MicrolensModel;
use plenosim::camera::truth::{exact_shift_px, TruthOptions};
use plenosim::camera::{Camera, FocusSetting, Sensor};
use plenosim::optics::batch::Precision;
use plenosim::optics::dispersion::{state_at_wavelength, IndexLine};
use plenosim::render::tolerance::{
    plan, with_microlens_model, Fixed, Knob, Plan, ToleranceError, ToleranceRequest, SPP_NOISE_K,
    TRUTH_RAYS_ACROSS,
};

fn camera() -> Camera {
    spc(
        SIRONAR,
        FocusSetting::Distance(500.0),
        Some(5.6),
        Sensor::preset("paper-small").unwrap(),
        43,
    )
}

/// |S_thin − S_thick| and max over the red and blue lines of |S(λ) − S(index line)| at `o`,
/// from the truth called here with the planner's first grid.
fn terms(cam: &Camera, o: f64) -> (f64, f64) {
    let g = TruthOptions {
        rays_across: TRUTH_RAYS_ACROSS[0],
        views: None,
    };
    let thick = with_microlens_model(cam, MicrolensModel::Thick);
    let thin = with_microlens_model(cam, MicrolensModel::Thin);
    let s = exact_shift_px(&thick, Some(o), &g).unwrap();
    let d_thin = (exact_shift_px(&thin, Some(o), &g).unwrap() - s).abs();
    let line = IndexLine::named(&cam.lens.index_line).unwrap();
    let at = |nm: f64| {
        let state = state_at_wavelength(&cam.lens, &cam.state, nm).unwrap();
        let c = Camera {
            state,
            ..thick.clone()
        };
        (exact_shift_px(&c, Some(o), &g).unwrap() - s).abs()
    };
    (d_thin, at(line.long_nm).max(at(line.short_nm)))
}

/// Microlenses on the paper-small sensor: 7.74 mm / d_ML per axis (43 × 43).
fn microlenses(cam: &Camera) -> f64 {
    let d_ml = cam.mla.unwrap().mla.d_ml_mm;
    (cam.sensor.width_mm() / d_ml).min(43.0) * (cam.sensor.height_mm() / d_ml).min(43.0)
}

/// The smallest power of two with K/√(spp·M) ≤ budget, by hand.
fn spp_by_hand(budget: f64, m: f64) -> u32 {
    let need = (SPP_NOISE_K / budget).powi(2) / m;
    let mut spp = 1;
    while f64::from(spp) < need {
        spp *= 2;
    }
    spp
}

fn choice(p: &Plan, knob: Knob) -> &plenosim::render::tolerance::Choice {
    p.choices.iter().find(|c| c.knob == knob).unwrap()
}

#[test]
fn each_choice_is_taken_where_its_effect_fits_and_refused_below_the_noise() {
    let cam = camera();
    let (d_thin, d_disp) = terms(&cam, 500.0);
    let m = microlenses(&cam);
    assert!((m - 1849.0).abs() < 1e-9, "{m}");
    // The Sironar at 500 mm: thin microlenses and dispersion each move S by ~0.01 px.
    assert!((0.003..0.03).contains(&d_thin), "{d_thin}");
    assert!((0.003..0.03).contains(&d_disp), "{d_disp}");
    let objects = [Some(500.0)];

    // Large T (0.05 px): every approximation fits (their sum < T), the fewest samples.
    let p = plan(&cam, &objects, None, &ToleranceRequest::new(0.05)).unwrap();
    eprint!("{p}");
    assert!((p.thin_effect_px - d_thin).abs() < 1e-12);
    assert!((p.dispersion_effect_px.unwrap() - d_disp).abs() < 1e-12);
    assert!(d_thin + d_disp + p.f32_effect_px < 0.05);
    assert_eq!(p.microlens, MicrolensModel::Thin);
    assert!(!p.dispersion);
    assert_eq!(p.precision, Precision::F32);
    let approx = d_thin + d_disp + p.f32_effect_px;
    assert_eq!(p.spp, spp_by_hand(0.05 - approx, m));
    assert_eq!(p.spp, 1);
    assert!((p.spp_noise_px - SPP_NOISE_K / m.sqrt()).abs() < 1e-12);
    assert!(p.total_px <= 0.05);
    assert_eq!(choice(&p, Knob::Microlens).chosen, "thin");
    assert!(choice(&p, Knob::Dispersion).cost_saved > 0.5);

    // T just below the smaller of the two terms (computed above, independently of the planner):
    // the thin array and dispersion each exceed T alone and are refused; the f32 trace
    // (≤ 6e-4 px, README) still fits.
    let t_mid = 0.9 * d_thin.min(d_disp);
    let p = plan(&cam, &objects, None, &ToleranceRequest::new(t_mid)).unwrap();
    eprint!("{p}");
    assert_eq!(p.microlens, MicrolensModel::Thick);
    assert!(p.dispersion);
    assert_eq!(p.precision, Precision::F32);
    assert!(p.f32_effect_px < 6e-4 * 1.5, "{}", p.f32_effect_px);
    assert_eq!(p.spp, spp_by_hand(t_mid - p.f32_effect_px, m));

    // An explicit --spp wins, and the plan says what the planner alone would pick.
    let req = ToleranceRequest {
        fixed: Fixed {
            spp: Some(16),
            ..Fixed::default()
        },
        ..ToleranceRequest::new(0.05)
    };
    let p = plan(&cam, &objects, None, &req).unwrap();
    let c = choice(&p, Knob::Spp);
    assert_eq!(p.spp, 16);
    assert!(c.user_given && c.why.contains("would pick 1"), "{}", c.why);

    // Refused: a fixed spp whose noise alone (0.29/√(1·1849) = 6.7e-3 px) exceeds T.
    let req = ToleranceRequest {
        fixed: Fixed {
            spp: Some(1),
            ..Fixed::default()
        },
        ..ToleranceRequest::new(0.005)
    };
    match plan(&cam, &objects, None, &req) {
        Err(ToleranceError::Refused { reason, .. }) => {
            assert!(reason.contains("sampling noise"), "{reason}")
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
    // Refused: T far below the truth's resolution and below the noise at the largest spp
    // (0.29/√(4096·1849) = 1.05e-4 px).
    match plan(&cam, &objects, None, &ToleranceRequest::new(1e-5)) {
        Err(ToleranceError::Refused { reason, .. }) => eprintln!("refused: {reason}"),
        other => panic!("expected a refusal, got {other:?}"),
    }
    assert!(plan(&cam, &objects, None, &ToleranceRequest::new(-1.0)).is_err());
}

/// A plane occluder (scene frame) of side 400 mm, its centre at x = `x_mm`, 5 mm in front of the
/// lens's first vertex.
fn occluder(cam: &Camera, x_mm: f64) -> plenosim::scene::World {
    let first_z = cam.state.surfaces.first().unwrap().z_mm;
    let z = cam.sensor_z_mm - first_z + 5.0;
    common::world(&format!(
        "[[object]]\ntarget = \"plane\"\nsize_mm = 400.0\ntranslate = [{x_mm}, 0.0, {z}]\n"
    ))
}

#[test]
fn housing_is_kept_where_it_blocks_and_dropped_where_it_does_not() {
    let cam = camera();
    let objects = [Some(500.0)];
    let req = ToleranceRequest::new(0.05);
    // A half-plane (x > 0) across the axis right in front of the lens: about half of the rays
    // leaving the lens (their footprint there is nearly centred) are blocked.
    let half = occluder(&cam, 200.0);
    let p = plan(&cam, &objects, Some(&half), &req).unwrap();
    let f = p.housing_blocked_fraction.unwrap();
    assert!((0.35..0.65).contains(&f), "{f}");
    assert!(p.housing);
    assert_eq!(choice(&p, Knob::Housing).effect_px, None);
    // The same plane a metre to the side blocks nothing: dropped.
    let away = occluder(&cam, 1200.0);
    let p = plan(&cam, &objects, Some(&away), &req).unwrap();
    assert_eq!(p.housing_blocked_fraction, Some(0.0));
    assert!(!p.housing);
}

#[test]
fn render_cli_prints_the_plan_and_explicit_options_win() {
    let dir = tempfile::tempdir().unwrap();
    let cam = write_sironar_spc(dir.path(), Sensor::preset("paper-small").unwrap(), 43);
    let scene = write_star_scene(dir.path(), &cam, 500.0, 60.0);
    let out = dir.path().join("raw.exr");
    let o = plenosim(&[
        &"render",
        &"--camera",
        &cam,
        &"--scene",
        &scene,
        &"--tolerance-px",
        &"0.05",
        &"--spp",
        &"2",
        &"--quiet",
        &"-o",
        &out,
    ]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(out.is_file());
    assert!(err.contains("tolerance 0.05 px"), "{err}");
    assert!(err.contains("microlens model  thin"), "{err}");
    assert!(
        err.contains("fixed by --spp (the planner alone would pick 1)"),
        "{err}"
    );
    let sidecar: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("raw.exr.json")).unwrap()).unwrap();
    assert_eq!(sidecar["spp"], 2, "{sidecar}");
    assert_eq!(sidecar["trace_precision"], "f32", "{sidecar}");
    // A white image has no shift to keep.
    let o = plenosim(&[
        &"render",
        &"--camera",
        &cam,
        &"--white",
        &"--tolerance-px",
        &"0.05",
        &"-o",
        &dir.path().join("w.exr"),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("needs --scene"), "{}", stderr(&o));
}
