#![no_main]
//! `cargo fuzz run pose_table_parquet`: a measured_poses table (parquet) read and decoded.
mod scratch;
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = poecal::fuzzing::pose_table(data, "parquet", scratch::dir());
});
