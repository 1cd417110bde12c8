//! Every public model function on arbitrary input (NaN, ±∞, 0, subnormal, huge, negative, and
//! realistic values mixed): it returns a finite value or a `ModelError`, never NaN/∞ and never
//! panics. (Issue 7's property test for the paper's equations.)

use plenosim::model::pertuz::{self, PertuzModel, ShiftDistance};
use plenosim::model::{errors, hahne, projection, refocus, thin_lens, ModelError, SpcParams};
use proptest::prelude::*;

fn wild() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => -2.0..2.0f64,
        3 => -1000.0..1000.0f64,
        1 => any::<f64>(),
        1 => prop_oneof![Just(0.0), Just(-0.0), Just(f64::NAN), Just(f64::INFINITY),
                         Just(f64::NEG_INFINITY), Just(f64::MIN_POSITIVE), Just(1e300), Just(-1e300)],
    ]
}

fn positive_ish() -> impl Strategy<Value = f64> {
    prop_oneof![4 => 0.001..500.0f64, 1 => wild()]
}

fn any_camera() -> impl Strategy<Value = SpcParams> {
    (
        positive_ish(),
        wild(),
        positive_ish(),
        positive_ish(),
        positive_ish(),
        positive_ish(),
    )
        .prop_map(
            |(f_main_mm, x_mm, d_mm, f_m_mm, d_ml_mm, s_px_mm)| SpcParams {
                f_main_mm,
                x_mm,
                d_mm,
                f_m_mm,
                d_ml_mm,
                s_px_mm,
            },
        )
}

fn ok_finite(r: Result<f64, ModelError>) -> Result<(), TestCaseError> {
    if let Ok(v) = r {
        prop_assert!(v.is_finite(), "returned {v}");
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4096))]

    #[test]
    fn never_nan_or_inf(cam in any_camera(), v in wild(), w in wild()) {
        ok_finite(thin_lens::image_distance_mm(cam.f_main_mm, v))?;
        ok_finite(thin_lens::object_distance_mm(cam.f_main_mm, v))?;
        ok_finite(cam.delta())?;
        ok_finite(cam.delta_x0())?;
        ok_finite(cam.f_uv_st_mm())?;
        // o_f is the one documented infinity (d = f_M).
        if let Ok(o_f) = cam.focus_distance_mm() {
            prop_assert!(o_f.is_finite() || (o_f == f64::INFINITY && cam.is_focused_at_infinity()));
        }
        ok_finite(refocus::alpha(&cam, v))?;
        ok_finite(refocus::shift_from_alpha_px(&cam, v))?;
        ok_finite(refocus::shift_px(&cam, v))?;
        ok_finite(refocus::shift_x0_px(&cam, v))?;
        ok_finite(refocus::distance_mm(&cam, v))?;
        ok_finite(refocus::distance_x0_mm(&cam, v))?;
        ok_finite(refocus::shift_at_infinity_px(&cam))?;
        if let Ok(Some(o)) = refocus::shift_pole_distance_mm(&cam) { prop_assert!(o.is_finite() && o > 0.0); }
        ok_finite(errors::err_s(&cam, v))?;
        ok_finite(errors::err_s_lambda(&cam, v))?;
        ok_finite(errors::err_s_lambda_limit(&cam))?;
        ok_finite(errors::err_o_tilde(&cam, v))?;
        ok_finite(errors::err_o_tilde_lambda(&cam, v))?;
        ok_finite(errors::err_s_tilde(&cam, v))?;
        ok_finite(errors::err_s_tilde_lambda(&cam, v))?;
        if let Ok(Some(l)) = errors::err_o_tilde_pole_lambda(&cam) { prop_assert!(l.is_finite() && l > 0.0); }
        if let Ok(Some(l)) = errors::err_s_tilde_pole_lambda(&cam) { prop_assert!(l.is_finite() && l > 0.0); }
        ok_finite(projection::d_mli_mm(&cam))?;
        ok_finite(projection::d_mli_x0_mm(&cam))?;
        ok_finite(projection::d_mli_px(&cam))?;
        ok_finite(projection::m_proj(&cam))?;
        ok_finite(projection::m_proj_dansereau(&cam))?;
        ok_finite(hahne::metric_disparity_mm(&cam, v))?;
        ok_finite(hahne::intersection_z_mm(&cam, v))?;
        ok_finite(hahne::refocus_distance_mm(&cam, v))?;
        if let Ok(r) = hahne::chief_ray(&cam, 3, w) {
            prop_assert!(r.slope.is_finite() && r.y0_mm.is_finite());
        }
        ok_finite(pertuz::rho(&cam, v))?;
        ok_finite(pertuz::a1_ratio_pertuz_over_corrected(&cam))?;
        let direct = [
            pertuz::pertuz_params(&cam),
            pertuz::corrected_params(&cam),
            pertuz::corrected_params_x0(&cam),
        ];
        for m in direct.into_iter().flatten() {
            prop_assert!(m.o_f_mm.is_finite() && m.a0.is_finite() && m.a1.is_finite(), "{m:?}");
            ok_finite(m.distance_mm(v))?;
        }
        let m = PertuzModel { o_f_mm: w, a0: v, a1: w };
        ok_finite(m.distance_mm(v))?;
        ok_finite(pertuz::rmse_mm(&m, &[ShiftDistance { s_px: v, o_mm: w }]))?;
    }
}
