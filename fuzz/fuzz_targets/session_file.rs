#![no_main]
//! `cargo fuzz run session_file`: poecal::fuzzing::session_file on arbitrary bytes.
mod scratch;
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = poecal::fuzzing::session_file(data, scratch::dir());
});
