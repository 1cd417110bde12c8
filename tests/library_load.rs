//! Every library lens loads and traces (paraxial + exact on-axis bundle) or is listed with a reason.
use std::path::PathBuf;

use plenosim::optics::library::{find_library_dir, load_library};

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
    println!("library {}: {} lenses, {} usable ({} with stop/axial-beam apertures only), unusable by reason: {:?}",
        dir.display(), c.total, c.usable, c.usable_stop_only, c.unusable_by_reason);
    for (e, r) in lib.unusable() {
        println!("UNUSABLE {} ({}): {r}", e.name, e.file);
    }
    for (e, u) in lib.usable().filter(|(_, u)| !u.notes.is_empty()) {
        println!("NOTES {}: {:?}", e.name, u.notes);
    }
    let unusable = lib.unusable().count();
    assert_eq!(c.usable + unusable, c.total);
}
