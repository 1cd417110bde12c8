//! The study's `REPORT.md` section: setup, table, chart, and one sentence per knob saying what it
//! costs and what it buys.
use std::path::Path;

use super::knob::{Knob, MainLensModel, Setting};
use super::output::TradeoffFiles;
use super::result::{TradeoffResult, TradeoffRow};
use crate::camera::mla::MicrolensModel;
use crate::experiments::report::{self, fmt_opt, fmt_sig, Table};
use crate::experiments::ExperimentError;
use crate::lightfield::{FocusMeasure, Interpolation, RefocusMethod};
use crate::optics::batch::Precision;
use crate::optics::diffraction::DiffractionMode;

/// The `REPORT.md` section: setup, table, chart, one sentence per knob (what it costs and buys),
/// and the link to the stability map for where the models fail.
pub fn section_md(
    r: &TradeoffResult,
    files: &TradeoffFiles,
    out: &Path,
) -> Result<String, ExperimentError> {
    let c = &r.config;
    let ratio = |a: Option<&TradeoffRow>, b: Option<&TradeoffRow>| match (a, b) {
        (Some(a), Some(b)) if a.time_s > 0.0 => Some(b.time_s / a.time_s),
        _ => None,
    };
    let err = |x: Option<&TradeoffRow>| fmt_opt(x.map(|x| x.error_px), 2);
    let lo = c.spp.first().map_or(String::new(), |s| s.to_string());
    let hi = c.spp.last().map_or(String::new(), |s| s.to_string());
    let spp = |n: u32| r.row(Setting::Spp(n));
    let spp_lo = c.spp.first().and_then(|&n| spp(n));
    let spp_ref = c.spp.last().and_then(|&n| spp(n));
    let spp_mid = c.spp.len().checked_sub(2).and_then(|i| spp(c.spp[i]));
    let refocus = |method, measure| r.row(Setting::Refocus { method, measure });
    let of_method = |method| {
        r.rows_of(Knob::RefocusFocusMeasure)
            .filter(move |x| matches!(x.setting, Setting::Refocus { method: m, .. } if m == method))
    };
    let bil = of_method(RefocusMethod::Bilinear).collect::<Vec<_>>();
    let bil_lap = refocus(RefocusMethod::Bilinear, FocusMeasure::Laplacian);
    let ph_lap = refocus(RefocusMethod::PhaseShift, FocusMeasure::Laplacian);
    let phase_worst =
        of_method(RefocusMethod::PhaseShift).max_by(|a, b| a.error_px.total_cmp(&b.error_px));
    let worst_other = r
        .rows
        .iter()
        .filter(|x| x.knob != Knob::MainLensModel)
        .max_by(|a, b| a.error_px.total_cmp(&b.error_px));
    let base_noise = spp(c.base_spp).map(|x| x.error_px);
    let verdict = |e: Option<f64>| match e {
        Some(e) if e < 0.01 => "below the 0.01 px level of the paper's measurements",
        Some(_) => "not negligible at the 0.01 px level of the paper's measurements",
        None => "not measured",
    };
    let dec_auto = r.row(Setting::Decode(Interpolation::Auto));
    let dec_bil = r.row(Setting::Decode(Interpolation::Bilinear));
    let dec_bic = r.row(Setting::Decode(Interpolation::Bicubic));
    let thin = r.row(Setting::Mla(MicrolensModel::Thin));
    let thick = r.row(Setting::Mla(MicrolensModel::Thick));
    let f32r = r.row(Setting::TracePrecision(Precision::F32));
    let f64r = r.row(Setting::TracePrecision(Precision::F64));
    let parax = r.row(Setting::MainLens(MainLensModel::Paraxial));
    let exact = r.row(Setting::MainLens(MainLensModel::ExactTrace));
    let tr = &r.trace;
    let diffraction = |mode| r.row(Setting::Diffraction(mode));
    let (d_off, d_airy, d_hurb) = (
        diffraction(DiffractionMode::Off),
        diffraction(DiffractionMode::Airy),
        diffraction(DiffractionMode::Hurb),
    );
    let sentences = [
        format!(
            "- **spp**: {lo} → {hi} spp costs {}× the time (renders dominate) and takes the error \
             against {hi} spp from {} px (at {lo} spp) to {} px (at {}); against Eq. 6 every spp stays \
             at ≈ {} px, the Sironar's aberration bias, which more samples cannot remove.",
            fmt_opt(ratio(spp_lo, spp_ref), 2),
            err(spp_lo),
            err(spp_mid),
            spp_mid.map_or(String::new(), |x| format!("{} spp", x.variant)),
            fmt_opt(spp_ref.map(|x| x.error_vs_eq6_px), 2),
        ),
        format!(
            "- **refocus · focus measure**: bilinear refocusing searches {}× faster than phase-shift \
             (Laplacian: {} s vs {} s) but is off by {} px on average (max {} px) with every focus \
             measure: its fractional-shift low-pass pulls the optimum toward shifts where the outer \
             views move by whole pixels. With phase-shift refocusing the focus measures agree to {} \
             px (largest: {}).",
            fmt_opt(ratio(bil_lap, ph_lap), 2),
            fmt_opt(bil_lap.map(|x| x.time_s), 2),
            fmt_opt(ph_lap.map(|x| x.time_s), 2),
            fmt_opt(bil.iter().map(|x| x.error_px).reduce(f64::min), 2),
            fmt_opt(bil.iter().map(|x| x.max_error_px).reduce(f64::max), 2),
            fmt_opt(phase_worst.map(|x| x.error_px), 2),
            phase_worst.map_or(String::new(), |x| x.variant.clone()),
        ),
        format!(
            "- **decode interpolation**: {} decodes and searches in {} s, bilinear in {} s, bicubic \
             in {} s; against bicubic, auto differs by {} px and bilinear by {} px.",
            dec_auto.map_or("auto".into(), |x| x.variant.clone()),
            fmt_opt(dec_auto.map(|x| x.time_s), 2),
            fmt_opt(dec_bil.map(|x| x.time_s), 2),
            fmt_opt(dec_bic.map(|x| x.time_s), 2),
            err(dec_auto),
            err(dec_bil),
        ),
        format!(
            "- **MLA model**: the thin array renders in {}× the thick array's time and moves S by \
             {} px on average ({:+.4} px signed; the sampling noise at {} spp is {} px), {}. The \
             thin lens sits at the thick lens's rear principal plane, t(1 − 1/n) behind the thick \
             one's front principal plane (its curved vertex), so Eq. 6 with d + t(1 − 1/n) \
             predicts {:+.4} px; the exact-ray truth, free of image processing, gives {} px (its \
             difference from Eq. 6 is the thick microlens's own aberration and the truth's \
             sampling); the measured change minus the truth's, {} px, is the difference of the \
             image-processing terms (decode, refocus, search) between the two renders.",
            fmt_opt(ratio(thick, thin), 2),
            err(thin),
            r.thin_measured_shift_change_px,
            c.base_spp,
            fmt_opt(base_noise, 2),
            verdict(thin.map(|x| x.error_px)),
            r.thin_predicted_shift_change_px,
            r.thin_exact_shift_change_px
                .map_or("(not computed)".to_string(), |v| format!("{v:+.4}")),
            r.thin_exact_shift_change_px
                .map_or("(not computed)".to_string(), |v| format!(
                    "{:+.4}",
                    r.thin_measured_shift_change_px - v
                )),
        ),
        format!(
            "- **trace precision**: the f32 main-lens trace renders the stars in {}× the f64 time \
             (trace alone: {:.2} M vs {:.2} M rays/s on one thread) and moves S by {} px (max {} \
             px), {}; on the camera's own rays it deviates from f64 by at most {} sub-aperture px at \
             the targets (RMS {}) and {} of {} rays change fate (pass / stopped). The renderer \
             itself traces in f64.",
            fmt_opt(ratio(f64r, f32r), 2),
            tr.f32_rays_per_s * 1e-6,
            tr.f64_rays_per_s * 1e-6,
            err(f32r),
            fmt_opt(f32r.map(|x| x.max_error_px), 2),
            verdict(f32r.map(|x| x.error_px)),
            fmt_sig(tr.max_deviation_subaperture_px, 2),
            fmt_sig(tr.rms_deviation_subaperture_px, 2),
            tr.status_mismatch,
            tr.rays,
        ),
        format!(
            "- **main-lens model**: Eq. 6 gives S in {} s instead of {} s of rendering and \
             searching, and is off the exact-trace measurement by {} px on average (max {} px; \
             off the exact-ray truth S_exact, the optics alone, by {} px): \
             for this lens at f/5.6 the paraxial model is {} (largest error of the other knobs: \
             {} {}, {} px; the stability map below says where the models fail outright).",
            fmt_opt(parax.map(|x| x.time_s), 2),
            fmt_opt(exact.map(|x| x.time_s), 3),
            err(parax),
            fmt_opt(parax.map(|x| x.max_error_px), 2),
            fmt_opt(parax.and_then(|x| x.error_vs_exact_px), 2),
            verdict(parax.map(|x| x.error_px)),
            worst_other.map_or("", |x| x.knob.name()),
            worst_other.map_or("", |x| x.variant.as_str()),
            fmt_opt(worst_other.map(|x| x.error_px), 2),
        ),
        format!(
            "- **diffraction** (550 nm, at the stop and the microlenses): Airy renders, decodes and \
             searches in {}× the time of `off`, HURB in {}×; against Airy, `off` moves S by {} px \
             and HURB by {} px, {}.",
            fmt_opt(ratio(d_off, d_airy), 2),
            fmt_opt(ratio(d_off, d_hurb), 2),
            err(d_off),
            err(d_hurb),
            verdict(d_off.map(|x| x.error_px)),
        ),
    ];
    let mut t = Table::new(
        "tradeoff_md",
        &[
            "knob",
            "variant",
            "time (s)",
            "mean |ΔS| (px)",
            "max |ΔS| (px)",
            "mean |S − Eq. 6| (px)",
            "mean |S − S_exact| (px)",
            "reference",
            "timed",
        ],
    );
    for x in &r.rows {
        t.push(vec![
            x.knob.name().to_string(),
            x.variant.clone(),
            fmt_sig(x.time_s, 3),
            fmt_sig(x.error_px, 2),
            fmt_sig(x.max_error_px, 2),
            fmt_sig(x.error_vs_eq6_px, 2),
            fmt_opt(x.error_vs_exact_px, 2),
            x.reference.clone(),
            x.timed.clone(),
        ])?;
    }
    Ok(format!(
        "Setup `{}`, {} target distances ({:.0} … {:.0} mm), {} views; white images at {} spp. Each \
         knob is varied alone; the error is the mean over the distances of |S − S_reference| (paper \
         sign), the reference being the knob's most expensive variant (Eq. 6 is not the truth for \
         a real lens: the Sironar's spherical aberration moves every S by ≈ −0.03 px, see the \
         Eq. 6 column; S_exact, the exact-ray truth of the optics, is the column beside it). Times are wall times of this run on this machine (shared cores: ratios mean more \
         than absolute values). Where each model stops being trustworthy at all is the stability \
         map (next section, [stability.csv](stability.csv)). [data]({})\n\n![speed against accuracy]({})\n\n{}\n{}\n",
        r.setup,
        r.distances_mm.len(),
        r.distances_mm.first().copied().unwrap_or(f64::NAN),
        r.distances_mm.last().copied().unwrap_or(f64::NAN),
        c.views.map_or("all".to_string(), |v| format!("{v} × {v}")),
        c.white_spp,
        report::rel_link(&files.csv_path, out),
        report::rel_link(&files.png_path, out),
        t.to_markdown(),
        sentences.join("\n"),
    ))
}
