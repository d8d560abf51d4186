//! What a bag path names: one `.mcap` file, or a rosbag2 folder (`metadata.yaml` and its
//! split files, read in the order `relative_file_paths` lists them). SQLite (`.db3`) bags and
//! ROS 1 `.bag` files are refused with how to convert them; so are per-file compressed splits.
//!
//! `metadata.yaml` is read for three keys only — `storage_identifier`,
//! `relative_file_paths` and the per-topic `message_count` (to count what a damaged split
//! lost) — by a line reader of the block layout rosbag2 and `rosbags` write, rather than by a
//! YAML library (none is in the dependency tree, and nothing else of the file is used).

use std::path::{Path, PathBuf};

/// How to convert a bag that is not MCAP.
pub const CONVERT_HINT: &str = "convert it to MCAP: `ros2 bag convert -i IN -o out.yaml` (with `storage_id: mcap` in out.yaml) or `rosbags-convert --src IN --dst OUT` (pip install rosbags; also converts ROS 1 .bag files)";

/// The files of a bag and what its metadata says.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BagFiles {
    /// The MCAP files, in recording order.
    pub files: Vec<PathBuf>,
    /// `metadata.yaml`'s message count per topic (empty for a lone `.mcap`).
    pub counts: Vec<(String, u64)>,
    /// The metadata file, when the bag is a folder.
    pub metadata: Option<PathBuf>,
}

fn refuse_ext(path: &Path) -> Option<String> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match ext.as_str() {
        "db3" => Some(format!(
            "is a SQLite (.db3) rosbag2 file; poecal reads MCAP bags: {CONVERT_HINT}"
        )),
        "bag" => Some(format!(
            "is a ROS 1 bag; poecal reads ROS 2 MCAP bags: {CONVERT_HINT}"
        )),
        "zstd" | "zst" | "lz4" => Some(format!(
            "is a whole-file compressed split (rosbag2 compression_mode: file); decompress it (zstd -d) or re-record with MCAP chunk compression (--compression-mode message / storage preset)"
        )),
        _ => None,
    }
}

/// Whether a path names a bag (an `.mcap` file or a folder with `metadata.yaml`, or a `.db3`
/// or `.bag` file, which are refused when read).
pub fn is_bag_path(path: &Path) -> bool {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    matches!(ext.as_str(), "mcap" | "db3" | "bag") || path.join("metadata.yaml").is_file()
}

/// Resolves a bag path; the error message says what the path is instead.
pub fn resolve(path: &Path) -> Result<BagFiles, String> {
    if let Some(m) = refuse_ext(path) {
        return Err(m);
    }
    if path.is_file() {
        return Ok(BagFiles {
            files: vec![path.to_path_buf()],
            ..BagFiles::default()
        });
    }
    if !path.is_dir() {
        return Err("no such bag (an .mcap file or a rosbag2 folder with metadata.yaml)".into());
    }
    let meta = path.join("metadata.yaml");
    if !meta.is_file() {
        let mut mcaps: Vec<PathBuf> = std::fs::read_dir(path)
            .map_err(|e| e.to_string())?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
            .collect();
        mcaps.sort();
        if mcaps.is_empty() {
            return Err("a folder without metadata.yaml or .mcap files: not a rosbag2 bag".into());
        }
        return Ok(BagFiles {
            files: mcaps,
            ..BagFiles::default()
        });
    }
    let text = std::fs::read_to_string(&meta).map_err(|e| format!("metadata.yaml: {e}"))?;
    let m = parse_metadata(&text);
    match m.storage.as_deref() {
        Some("mcap") | None => {}
        Some("sqlite3") => {
            return Err(format!(
                "a SQLite rosbag2 bag (metadata.yaml storage_identifier: sqlite3); poecal reads MCAP bags: {CONVERT_HINT}"
            ));
        }
        Some(other) => {
            return Err(format!(
                "metadata.yaml storage_identifier: {other}; poecal reads MCAP bags: {CONVERT_HINT}"
            ));
        }
    }
    let mut files = Vec::new();
    for f in &m.files {
        let p = path.join(f);
        if let Some(msg) = refuse_ext(&p) {
            return Err(format!("split file {f} {msg}"));
        }
        if !p.is_file() {
            return Err(format!(
                "metadata.yaml lists split file {f}, which is not in the folder"
            ));
        }
        files.push(p);
    }
    if files.is_empty() {
        return Err("metadata.yaml lists no relative_file_paths: an empty bag".into());
    }
    Ok(BagFiles {
        files,
        counts: m.counts,
        metadata: Some(meta),
    })
}

#[derive(Debug, Default)]
struct Metadata {
    storage: Option<String>,
    files: Vec<String>,
    counts: Vec<(String, u64)>,
}

/// A scalar's text without quotes.
fn scalar(v: &str) -> String {
    let v = v.trim();
    v.strip_prefix(['"', '\''])
        .and_then(|v| v.strip_suffix(['"', '\'']))
        .unwrap_or(v)
        .to_string()
}

fn parse_metadata(text: &str) -> Metadata {
    let mut m = Metadata::default();
    let (mut in_files, mut files_indent) = (false, 0);
    // The name and message count of the current list item (a topic's, or a file's: no name).
    let (mut name, mut count): (Option<String>, Option<u64>) = (None, None);
    let flush = |name: &mut Option<String>, count: &mut Option<u64>, m: &mut Metadata| {
        if let (Some(n), Some(c)) = (name.take(), count.take()) {
            m.counts.push((n, c));
        }
        *count = None;
    };
    for line in text.lines() {
        let indent = line.len() - line.trim_start().len();
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        if in_files {
            if let Some(item) = t.strip_prefix("- ").filter(|_| indent >= files_indent) {
                m.files.push(scalar(item));
                continue;
            }
            in_files = false;
        }
        if t.starts_with("- ") {
            flush(&mut name, &mut count, &mut m);
        }
        let t = t.trim_start_matches("- ");
        let Some((key, value)) = t.split_once(':') else {
            continue;
        };
        let value = value.trim();
        match key.trim() {
            "storage_identifier" => m.storage = Some(scalar(value)),
            "relative_file_paths" => {
                if let Some(list) = value.strip_prefix('[').and_then(|v| v.strip_suffix(']')) {
                    m.files
                        .extend(list.split(',').map(scalar).filter(|s| !s.is_empty()));
                } else {
                    (in_files, files_indent) = (true, indent);
                }
            }
            "name" => name = Some(scalar(value)),
            "message_count" => count = value.parse().ok(),
            _ => {}
        }
    }
    flush(&mut name, &mut count, &mut m);
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metadata_gives_storage_files_and_counts() {
        let text = "rosbag2_bagfile_information:\n  version: 8\n  storage_identifier: mcap\n  duration:\n    nanoseconds: 5\n  relative_file_paths:\n  - cal_0.mcap\n  - cal_1.mcap\n  topics_with_message_count:\n  - message_count: 12\n    topic_metadata:\n      name: /joint_states\n      type: sensor_msgs/msg/JointState\n  - topic_metadata:\n      name: /tmac\n      offered_qos_profiles: ''\n    message_count: 3\n  files:\n  - path: cal_0.mcap\n";
        let m = parse_metadata(text);
        assert_eq!(m.storage.as_deref(), Some("mcap"));
        assert_eq!(m.files, ["cal_0.mcap", "cal_1.mcap"]);
        // message_count before or after the topic's name.
        assert_eq!(
            m.counts,
            [("/joint_states".to_string(), 12), ("/tmac".to_string(), 3)]
        );
    }
}
