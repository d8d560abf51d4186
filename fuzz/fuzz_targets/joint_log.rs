#![no_main]
//! `cargo fuzz run joint_log`: poecal::fuzzing::joint_log on arbitrary bytes.
mod scratch;
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = poecal::fuzzing::joint_log(data, scratch::dir());
});
