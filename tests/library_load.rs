//! Every library lens loads and traces (paraxial + exact on-axis bundle) or is listed with a
//! specific reason; the first-order data of every usable state is checked against exact traces of
//! near-axial rays (an independent route: vector Snell through the real surfaces).
use std::collections::BTreeSet;
use std::path::PathBuf;

use glam::DVec3;
use plenosim::optics::library::{
    f_number_from_name, find_library_dir, load_library, read_index, resolve_name,
};
use plenosim::optics::trace::{trace, trace_range, Direction, NoLog, Ray};
use plenosim::optics::NewtonSettings;

fn library_dir() -> PathBuf {
    find_library_dir(None).unwrap_or_else(|e| {
        panic!("the lens library is required for this test (../shared/lenses/library beside the crate): {e}")
    })
}

#[test]
fn every_lens_usable_or_listed_with_reason() {
    let dir = library_dir();
    let lib = load_library(&dir).expect("library index");
    let c = lib.counts();
    println!(
        "library {}: {} lenses, {} usable ({} with stop-only apertures), {} unusable, by reason: {:?}",
        dir.display(),
        c.total,
        c.usable,
        c.usable_stop_only,
        c.total - c.usable,
        c.unusable_by_reason
    );
    let with_note = |pat: &str| {
        lib.usable()
            .filter(|(_, u)| u.notes.iter().any(|n| n.contains(pat)))
            .count()
    };
    println!(
        "normalisations among usable lenses: f-number from the name {}, odd aspheric terms dropped {}, flat-base aspheres {}, stop-only apertures {}",
        with_note("taken from the name"),
        with_note("odd aspheric"),
        with_note("flat-base"),
        with_note("stop only")
    );
    for (e, r) in lib.unusable() {
        println!("UNUSABLE {} ({}): {r}", e.name, e.file);
    }
    // Every index row is present exactly once, in index order.
    let index = read_index(&dir).expect("index");
    assert_eq!(lib.lenses.len(), index.len());
    for (l, e) in lib.lenses.iter().zip(&index) {
        assert_eq!(&l.entry, e);
    }
    let files: BTreeSet<&str> = index.iter().map(|e| e.file.as_str()).collect();
    assert_eq!(files.len(), index.len(), "duplicate files in index.json");
    let unusable = lib.unusable().count();
    assert_eq!(c.usable + unusable, c.total);
    for (e, r) in lib.unusable() {
        assert!(
            r.to_string().len() > 20,
            "{}: reason too vague: {r}",
            e.name
        );
    }
    assert!(
        c.usable * 10 >= c.total * 9,
        "fewer than 90 % usable: {c:?}"
    );

    // Independent check of every usable state: exact rays at 1e-4 of the pupil.
    let mut states = 0;
    for (e, u) in lib.usable() {
        assert_eq!(
            u.points.len(),
            u.lens.zoom_positions_mm.len().max(1),
            "{}",
            e.name
        );
        for p in &u.points {
            let st = u.lens.state(0.0, p.zoom_mm).expect("state");
            let fo = &p.first_order;
            // (1) EFL and rear focal point from a ray parallel to the axis.
            let h = 1e-4 * fo.entrance_pupil_radius_mm;
            let r = trace(
                &st,
                Ray::new(DVec3::new(0.0, h, -10.0), DVec3::Z),
                Direction::Forward,
            )
            .passed()
            .unwrap_or_else(|| panic!("{}: near-axial ray blocked", e.name));
            let efl = -h / r.direction.y;
            assert!(
                (efl - fo.efl_mm).abs() < 1e-5 * fo.efl_mm.abs(),
                "{} zoom {:?}: EFL exact {efl} vs paraxial {}",
                e.name,
                p.zoom_mm,
                fo.efl_mm
            );
            let z_f = r.origin.z - r.origin.y * r.direction.z / r.direction.y;
            assert!(
                (z_f - fo.rear_focal_z_mm).abs() < 1e-5 * fo.efl_mm.abs(),
                "{}: rear focus {z_f} vs {}",
                e.name,
                fo.rear_focal_z_mm
            );
            // (2) Exit pupil: a ray from the stop centre at a tiny angle, traced through the rear
            // group; its image-space line crosses the axis at the exit pupil.
            let k = st.stop_index;
            let z_stop = st.surfaces[k].z_mm;
            let ray = Ray::new(DVec3::new(0.0, 0.0, z_stop), DVec3::new(0.0, 1e-7, 1.0));
            let out = trace_range(
                &st,
                ray,
                k + 1..st.len(),
                Direction::Forward,
                NewtonSettings::default(),
                &mut NoLog,
            );
            let xp = match out.passed() {
                Some(r) if k + 1 < st.len() => {
                    r.origin.z - r.origin.y * r.direction.z / r.direction.y
                }
                _ => z_stop,
            };
            let x_exact = xp - fo.h_cam_z_mm;
            let tol = 1e-5 * fo.efl_mm.abs().max(fo.x_mm.abs());
            assert!(
                (x_exact - fo.x_mm).abs() < tol,
                "{} zoom {:?}: X exact {x_exact} vs paraxial {}",
                e.name,
                p.zoom_mm,
                fo.x_mm
            );
            states += 1;
        }
    }
    println!("{states} usable states checked against exact near-axial traces");
}

#[test]
fn names_resolve_and_f_numbers_parse() {
    let dir = library_dir();
    let (e, u) = resolve_name(&dir, "canon ef 14mm f/2.8").expect("word match");
    assert_eq!(e.file, "canon-ef-14mm-f-2-8-l-usm.json");
    assert!((u.design().efl_mm - 14.2).abs() < 0.5);
    assert!(
        resolve_name(&dir, "CANON").is_err(),
        "ambiguous name must be an error"
    );
    assert!(resolve_name(&dir, "no such lens xyz").is_err());
    assert!(matches!(
        plenosim::optics::library::analyse_json_str("{", std::path::Path::new("x.json")),
        Err(plenosim::optics::library::UnusableReason::Read(_))
    ));
    assert_eq!(f_number_from_name("CANON EF 50mm f/1.2"), Some(1.2));
    assert_eq!(
        f_number_from_name("RICOH LENS A16 24-85mm F3.5-5.5"),
        Some(3.5)
    );
    assert_eq!(
        f_number_from_name("SIGMA 17-40mm f/1.8 DC | Art"),
        Some(1.8)
    );
    assert_eq!(f_number_from_name("FUJINON XF 16mm"), None);
}

/// The stop-only fallback (importer run on the lens scaled by 2^20, then scaled back) must give the
/// same first-order data as the ordinary import, for the six shared lenses that import normally.
#[test]
fn stop_only_import_matches_ordinary_import() {
    use plenosim::optics::import::import_json_file;
    use plenosim::optics::library::import_json_stop_only;
    use plenosim::optics::paraxial::Conjugate;
    use plenosim::optics::FirstOrder;
    let dir = library_dir().join("..");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).expect("shared lenses") {
        let p = e.expect("entry").path();
        if p.extension().is_none_or(|x| x != "json") {
            continue;
        }
        let a = import_json_file(&p).unwrap_or_else(|e| panic!("{e}"));
        let b = import_json_stop_only(&std::fs::read_to_string(&p).unwrap(), &p)
            .unwrap_or_else(|e| panic!("{e}"));
        let zooms: Vec<Option<f64>> = if a.is_zoom() {
            a.zoom_positions_mm.iter().map(|&z| Some(z)).collect()
        } else {
            vec![None]
        };
        for z in zooms {
            let fa = FirstOrder::compute(&a.state(0.0, z).unwrap(), Conjugate::Infinity).unwrap();
            let fb = FirstOrder::compute(&b.state(0.0, z).unwrap(), Conjugate::Infinity).unwrap();
            for (x, y, what) in [
                (fa.efl_mm, fb.efl_mm, "efl"),
                (fa.x_mm, fb.x_mm, "x"),
                (fa.h_cam_mm, fb.h_cam_mm, "h_cam"),
                (fa.exit_pupil_mm, fb.exit_pupil_mm, "exit pupil"),
                (
                    fa.entrance_pupil_radius_mm,
                    fb.entrance_pupil_radius_mm,
                    "EP radius",
                ),
                (fa.f_number, fb.f_number, "f-number"),
            ] {
                assert!(
                    (x - y).abs() <= 1e-12 * x.abs().max(1.0),
                    "{}: {what} {x} vs {y}",
                    p.display()
                );
            }
        }
        n += 1;
    }
    assert!(n >= 6, "expected the six shared JSON lenses, found {n}");
}
