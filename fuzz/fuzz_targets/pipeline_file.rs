#![no_main]
//! `cargo fuzz run pipeline_file`: poecal::fuzzing::pipeline_file on arbitrary bytes.
mod scratch;
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = poecal::fuzzing::pipeline_file(data, scratch::dir());
});
