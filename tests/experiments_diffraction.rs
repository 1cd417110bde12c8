//! What diffraction changes (issue 27, item 4), against independent closed forms:
//! - the Siemens-star MTF of a diffraction-limited lens (Zeiss Batis at f/16, Airy at the stop),
//!   divided by its geometric (`off`) MTF, follows the incoherent MTF of a circular pupil,
//!   (2/π)(acos x − x√(1 − x²)), x = ν λ N (the pixel, texture and interpolation blur divide out);
//! - the refocused-star MTF of an SPC is near 1 at low frequency and falls with frequency;
//! - the stability map's N* = s_px/(1.22 λ), and the SPC design's microlens f-number (matched to
//!   the main lens's working f-number, ≈ f/7 for the Sironar at 500 mm) against it.
mod common;

use plenosim::camera::Sensor;
use plenosim::experiments::diffraction::{
    diffraction_mtf, find_star_centre, render_mono_diffracted, star_mtf, star_mtfs,
    DiffractionConfig, WAVELENGTH_NM,
};
use plenosim::experiments::stability;
use plenosim::optics::diffraction::{DiffractionMode, DiffractionSettings};
use plenosim::render::psf::{point_spread, PsfRequest};

const BATIS: &str = "zeiss-batis-85mm-f1.8";

#[test]
fn airy_star_mtf_follows_the_circular_pupil_mtf() {
    let (o_mm, n, px_mm, spokes) = (10_000.0, 16.0, 0.0015, 24u32);
    let camera = common::conventional(BATIS, o_mm, n, Sensor::new(200, 200, px_mm).unwrap());
    // Working f-number of the focused lens, geometric (diffraction off).
    let psf = point_spread(
        &camera,
        &PsfRequest {
            object_mm: Some(o_mm),
            field_mm: [0.0, 0.0],
            diffraction: DiffractionSettings::default(),
            dispersion: false,
            rays: 20_000,
            seed: 0,
        },
    )
    .unwrap();
    let n_w = psf.working_f_number;
    let z = common::scene_z(&camera, o_mm);
    let world = common::world(&format!(
        "[[object]]\ntarget = \"siemens-star\"\nspokes = {spokes}\nsize_mm = 30.0\ntranslate = [0.0, 0.0, {z}]\n"
    ));
    let off = render_mono_diffracted(&camera, &world, 512, 3, DiffractionMode::Off).unwrap();
    let airy = render_mono_diffracted(&camera, &world, 512, 7, DiffractionMode::Airy).unwrap();
    let centre = find_star_centre(&off, [99.5, 99.5], spokes, 50.0, 2.0);

    let radii: Vec<f64> = (0..=10).map(|k| 30.0 + 5.0 * f64::from(k)).collect();
    let m_off = star_mtf(&off, centre, spokes, &radii);
    let m_airy = star_mtf(&airy, centre, spokes, &radii);
    // Pixel and texture blur divide out: MTF_airy/MTF_off is the pupil's diffraction MTF.
    let ratio: Vec<(f64, f64)> = m_airy
        .iter()
        .zip(&m_off)
        .map(|(a, o)| {
            assert!(
                o.mtf > 0.8,
                "geometric MTF {} at ν = {}",
                o.mtf,
                o.frequency_cyc_per_px
            );
            (a.frequency_cyc_per_px, a.mtf / o.mtf)
        })
        .collect();
    // Cutoff 1/(λN) in cycles per pixel.
    let deviation = |n: f64| {
        let nu_c = px_mm / (WAVELENGTH_NM * 1e-6 * n);
        let d: Vec<f64> = ratio
            .iter()
            .map(|&(nu, r)| r - diffraction_mtf(nu / nu_c))
            .collect();
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        let rms = (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt();
        (mean, rms, d)
    };
    let (mean, rms, d) = deviation(n_w);
    eprintln!(
        "MTF_airy/MTF_off − closed form at N_w = {n_w:.3}: mean {mean:+.4}, RMS {rms:.4}: {d:.3?}"
    );
    // The sampled Airy kicks leave a per-radius scatter of ≈ 0.05 at 512 spp; the curve as a
    // whole lies on the closed form.
    assert!(mean.abs() < 0.03 && rms < 0.08, "mean {mean}, RMS {rms}");
    // Least-squares f-number of the measured curve: within 10 % of the working f-number.
    let n_fit = (0..=1500)
        .map(|k| 10.0 + 0.01 * f64::from(k))
        .min_by(|a, b| deviation(*a).1.total_cmp(&deviation(*b).1))
        .unwrap();
    eprintln!("fitted N {n_fit:.2} vs working N {n_w:.3}");
    assert!((n_fit / n_w - 1.0).abs() < 0.1, "fitted N {n_fit} vs {n_w}");
}

#[test]
fn refocused_star_mtf_is_high_at_low_frequency_and_falls() {
    let setup = common::paper_setup("sironar", "paper-small", 43);
    let cfg = DiffractionConfig::quick();
    let (o_mm, curves) = star_mtfs(&setup, &cfg, &|_| {}).unwrap();
    assert!(
        o_mm > 100.0 && o_mm < 500.0,
        "star at {o_mm} mm (S > 0: nearer than o_f)"
    );
    assert_eq!(curves.len(), 3);
    for c in &curves {
        let lo = c.points.first().unwrap();
        let hi = c.points.last().unwrap();
        eprintln!(
            "{}: S {:.4} px, MTF {:.3} at {:.3}, {:.3} at {:.3}, MTF50 {:?}",
            c.mode.name(),
            c.shift_px,
            lo.mtf,
            lo.frequency_cyc_per_px,
            hi.mtf,
            hi.frequency_cyc_per_px,
            c.mtf50_cyc_per_px
        );
        // The star is refocused where Eq. 6 puts it (within the Sironar's aberration, < 0.1 px).
        assert!(
            (c.shift_px - cfg.star_shift_px).abs() < 0.1,
            "{}",
            c.shift_px
        );
        assert!(lo.frequency_cyc_per_px < 0.15 && hi.frequency_cyc_per_px > 0.45);
        assert!(lo.mtf > 0.5, "{}: MTF {} at low ν", c.mode.name(), lo.mtf);
        assert!(
            hi.mtf < lo.mtf - 0.2,
            "{}: MTF does not fall",
            c.mode.name()
        );
    }
}

#[test]
fn stability_column_is_the_airy_pixel_f_number() {
    for (sensor, px_mm, beyond) in [("paper-small", 0.020, false), ("imx264", 0.00345, true)] {
        let setup = common::paper_setup("sironar", sensor, 43);
        let row = stability::limits("sironar", &setup.params).unwrap();
        let n_star = px_mm / (1.22 * 550e-6);
        assert!((row.airy_pixel_f_number / n_star - 1.0).abs() < 1e-9);
        // The design matches the microlens to the main lens's image-side f-number:
        // 5.6 · o_f/(o_f − f) = 7.0 for the Sironar at 500 mm (paraxial, unit pupil magnification).
        assert!(
            (row.microlens_f_number / 7.0 - 1.0).abs() < 0.15,
            "{sensor}: microlens f/{}",
            row.microlens_f_number
        );
        assert_eq!(row.microlens_f_number > row.airy_pixel_f_number, beyond);
        let md = stability::table(&[row]).unwrap().to_markdown();
        assert!(
            md.contains(if beyond { "beyond N*" } else { "below N*" }),
            "{md}"
        );
    }
}
