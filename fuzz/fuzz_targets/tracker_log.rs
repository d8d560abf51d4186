#![no_main]
//! `cargo fuzz run tracker_log`: poecal::fuzzing::tracker_log on arbitrary bytes.
mod scratch;
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = poecal::fuzzing::tracker_log(data, scratch::dir());
});
