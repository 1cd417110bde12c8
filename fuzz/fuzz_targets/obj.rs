//! libFuzzer target `obj`: see plenosim::fuzzing::obj (the same entry point replays the
//! regressions in tests/fuzz_regressions.rs).
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    plenosim::fuzzing::obj(data);
});
