//! Files of a session folder named by a pattern with placeholders (`{fixture}/{socket}.csv`):
//! each path component matches literally or with one `{name}` in it.

use std::path::{Path, PathBuf};

/// A file matching the pattern, with the fixture and socket it names.
pub(super) struct Matched {
    pub(super) rel: String,
    pub(super) fixture: String,
    pub(super) socket: String,
}

/// The value of `{name}` in `text` for a component pattern `pat` with at most one
/// placeholder, or None when `text` does not match.
fn match_component(pat: &str, text: &str) -> Option<Option<(String, String)>> {
    let Some(open) = pat.find('{') else {
        return (pat == text).then_some(None);
    };
    let close = open + pat[open..].find('}')?;
    let (prefix, name, suffix) = (&pat[..open], &pat[open + 1..close], &pat[close + 1..]);
    let value = text.strip_prefix(prefix)?.strip_suffix(suffix)?;
    (!value.is_empty()).then(|| Some((name.to_string(), value.to_string())))
}

/// Every file under `dir` matching `pattern` (components separated by `/`), sorted by path.
pub(super) fn matching_files(dir: &Path, pattern: &str) -> Vec<Matched> {
    fn walk(dir: &Path, rel: &str, comps: &[&str], vars: Vec<(String, String)>, out: &mut Vec<Matched>) {
        let Some((first, rest)) = comps.split_first() else {
            return;
        };
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        let mut names: Vec<(String, PathBuf)> = entries
            .flatten()
            .map(|e| (e.file_name().to_string_lossy().into_owned(), e.path()))
            .collect();
        names.sort();
        for (name, path) in names {
            let Some(var) = match_component(first, &name) else {
                continue;
            };
            let mut vars = vars.clone();
            vars.extend(var);
            let rel = if rel.is_empty() {
                name.clone()
            } else {
                format!("{rel}/{name}")
            };
            if rest.is_empty() {
                if path.is_file() {
                    let get = |k: &str| vars.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone());
                    if let (Some(fixture), Some(socket)) = (get("fixture"), get("socket")) {
                        out.push(Matched { rel, fixture, socket });
                    }
                }
            } else if path.is_dir() {
                walk(&path, &rel, rest, vars, out);
            }
        }
    }
    let comps: Vec<&str> = pattern.split('/').filter(|c| !c.is_empty()).collect();
    let mut out = Vec::new();
    walk(dir, "", &comps, Vec::new(), &mut out);
    out
}
