#![no_main]
//! `cargo fuzz run model_file`: poecal::fuzzing::model_file on arbitrary bytes.
mod scratch;
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = poecal::fuzzing::model_file(data, scratch::dir());
});
