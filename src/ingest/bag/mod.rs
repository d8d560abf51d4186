//! ROS 2 bags as session logs: a `[joints]` or `[tracker]` section whose `path` is a bag (an
//! `.mcap` file or a rosbag2 folder) and which names a `topic`. The bag's messages become the
//! rows of the log ([`rows::BagRows`], behind the same row reader as a CSV file), so ingest,
//! quarantine and every later stage are unchanged.
//!
//! - [`files`]: what a bag path is (file, folder with `metadata.yaml` and split files; `.db3`
//!   and ROS 1 `.bag` refused with how to convert);
//! - [`read`]: streaming the MCAP records (the `mcap` crate), damage counted; [`route`]: the
//!   reader thread handing each topic its messages;
//! - [`msgs`]: the message types, CDR through the `re_cdr` crate;
//! - [`rows`]: a topic as rows; [`write`]: writing a session as a bag (`poecal simulate`).
//!
//! A bag knows nothing of session files: [`super::bag_section`] turns a `[joints]` or
//! `[tracker]` section into what these modules read.

pub mod files;
mod inflate;
pub mod msgs;
pub mod read;
pub mod route;
pub mod rows;
pub mod write;

/// The files a bag path stands for, relative to the session folder (for content hashes):
/// the path itself, or a folder's metadata.yaml and split files.
pub fn input_files(dir: &std::path::Path, path: &str) -> Vec<String> {
    let full = dir.join(path);
    if !full.is_dir() {
        return vec![path.to_string()];
    }
    match files::resolve(&full) {
        Ok(b) => b
            .metadata
            .iter()
            .chain(&b.files)
            .filter_map(|f| f.strip_prefix(dir).ok())
            .map(|f| f.display().to_string())
            .collect(),
        Err(_) => vec![path.to_string()],
    }
}
