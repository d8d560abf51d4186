#![no_main]
//! `cargo fuzz run urdf`: poecal::fuzzing::urdf (parse and import chains) on arbitrary bytes.
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = poecal::fuzzing::urdf(data);
});
