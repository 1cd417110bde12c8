//! CLI contracts of `plenosim lens info --json` and `lens trace-bench --json`, and the RMS-spot focus
//! refinement.

use plenosim::optics::file::load_lens;
use plenosim::optics::focus::{focus, refine_focus_rms, rms_spot_mm, FocusTarget};
use plenosim::optics::paraxial::{Conjugate, FirstOrder};

mod common;
use common::{lens_path, plenosim_json};

#[test]
fn info_json_has_the_paper_keys_with_library_values() {
    let p = lens_path("zeiss-batis-85mm-f1.8");
    let v = plenosim_json(&[&"lens", &"info", &p, &"--json"]);
    let st = load_lens(&p).unwrap().design_state().unwrap();
    let fo = FirstOrder::compute(&st, Conjugate::Infinity).unwrap();
    for (k, x) in [
        ("efl_mm", fo.efl_mm),
        ("bfl_mm", fo.bfl_mm),
        ("h_cam_mm", fo.h_cam_mm),
        ("h_scene_mm", fo.h_scene_mm),
        ("exit_pupil_mm", fo.exit_pupil_mm),
        ("exit_pupil_radius_mm", fo.exit_pupil_radius_mm),
        ("entrance_pupil_mm", fo.entrance_pupil_mm),
        ("entrance_pupil_radius_mm", fo.entrance_pupil_radius_mm),
        ("x_mm", fo.x_mm),
        ("f_number", fo.f_number),
    ] {
        assert_eq!(v[k].as_f64(), Some(x), "{k}");
    }
    // X = exit pupil − H_cam, both from the stop
    assert!((fo.x_mm - (fo.exit_pupil_mm - fo.h_cam_mm)).abs() < 1e-12);
    assert!(
        (v["f_number"].as_f64().unwrap() - 1.85).abs() < 1e-9,
        "sized at the nominal f-number"
    );
}

#[test]
fn trace_bench_json_keys() {
    let v = plenosim_json(&[
        &"lens",
        &"trace-bench",
        &lens_path("thick-singlet"),
        &"--rays",
        &"5000",
        &"--threads",
        &"1",
        &"--json",
    ]);
    assert_eq!(v["rays"], 5000);
    assert_eq!(v["threads"], 1);
    assert!(v["rays_per_s"].as_f64().unwrap() > 0.0);
}

#[test]
fn rms_refinement_does_not_worsen_the_paraxial_focus() {
    let lens = load_lens(&lens_path("zeiss-batis-85mm-f1.8")).unwrap();
    let target = FocusTarget::FromImagePlane(1500.0);
    let par = focus(&lens, target, None).unwrap();
    let rms_par = rms_spot_mm(&lens.state(par.focus, None).unwrap(), target, 8, 1.0).unwrap();
    let (p, rms) = refine_focus_rms(&lens, target, None, &par, 0.05).unwrap();
    assert!(rms <= rms_par, "refined {rms} vs paraxial {rms_par}");
    assert!((p - par.focus).abs() < 0.05);
    // the optimum is a real minimum: both neighbours are worse
    for dp in [-0.005, 0.005] {
        let r = rms_spot_mm(&lens.state(p + dp, None).unwrap(), target, 8, 1.0).unwrap();
        assert!(r >= rms, "neighbour {dp}: {r} < {rms}");
    }
}
