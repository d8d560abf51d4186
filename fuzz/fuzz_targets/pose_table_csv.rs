#![no_main]
//! `cargo fuzz run pose_table_csv`: a measured_poses table (csv) read and decoded.
mod scratch;
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = poecal::fuzzing::pose_table(data, "csv", scratch::dir());
});
