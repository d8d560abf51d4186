//! The bundled pipelines and the data they run on, compiled into the binary, so that an
//! installed `poecal` (`cargo install --path .` copies the binary only) runs its main job
//! from any folder.
//!
//! `poecal run [PIPELINE]` takes a pipeline file, or the name of a bundled pipeline
//! (`default`, `paper`, `ur10`, `nightly`). A name is looked up as `pipelines/<name>.toml`
//! in the current folder first (a checkout), then in the bundle. The bundle is written out
//! once — the pipeline files, their sessions' `session.toml` and raw logs, and the models —
//! to `$POECAL_DATA_DIR` (default `$XDG_DATA_HOME/poecal`, else `~/.local/share/poecal`)
//! under `bundled-<version>-<hash>/`, with the repository's layout, and run from there;
//! tables still go to `out/<name>` in the current folder (or `--out`). The folder is
//! written under a temporary name and renamed, so that two first runs at once cannot leave
//! a half-written bundle.

use std::path::{Path, PathBuf};

/// Bundled files: (path in the repository, bytes).
macro_rules! bundle {
    ($($path:literal),* $(,)?) => {
        &[$(($path, include_bytes!(concat!("../", $path)) as &[u8])),*]
    };
}

const FILES: &[(&str, &[u8])] = bundle![
    "pipelines/default.toml",
    "pipelines/paper.toml",
    "pipelines/ur10.toml",
    "pipelines/nightly.toml",
    "pipelines/points.toml",
    "pipelines/markers.toml",
    "pipelines/plan.toml",
    "pipelines/plan-ur10e.toml",
    "pipelines/real.toml",
    "pipelines/sockets.toml",
    "datasets/models/pa10.toml",
    "datasets/models/ur10e.toml",
    "datasets/pa10-sim/session.toml",
    "datasets/pa10-sim/joints.csv",
    "datasets/pa10-sim/tracker.csv",
    "datasets/ur10e-sim/session.toml",
    "datasets/ur10e-sim/joints.csv",
    "datasets/ur10e-sim/tracker.csv",
    "datasets/pa10-sim-smr1/session.toml",
    "datasets/pa10-sim-smr1/joints.csv",
    "datasets/pa10-sim-smr1/tracker.csv",
    "datasets/pa10-sim-markers/session.toml",
    "datasets/pa10-sim-markers/joints.csv",
    "datasets/pa10-sim-markers/tracker.csv",
    "datasets/pa10-sim-real/session.toml",
    "datasets/pa10-sim-real/joints.csv",
    "datasets/pa10-sim-real/tracker.csv",
    "datasets/panda-sockets/session.toml",
    "datasets/panda-sockets/model.toml",
    "datasets/panda-sockets/front/hole_0.csv",
    "datasets/panda-sockets/front/hole_1.csv",
    "datasets/panda-sockets/left/hole_0.csv",
    "datasets/panda-sockets/left/hole_1.csv",
    "datasets/panda-sockets/right/hole_0.csv",
    "datasets/panda-sockets/right/hole_1.csv",
    "datasets/pa10-cell/session.toml",
    "datasets/pa10-cell/cell.toml",
    "datasets/ur10e-cell/session.toml",
    "datasets/ur10e-cell/cell.toml",
    "datasets/fleet/robot=pa10-01/date=2026-12-01/session=a/session.toml",
    "datasets/fleet/robot=pa10-01/date=2026-12-01/session=a/joints.csv",
    "datasets/fleet/robot=pa10-01/date=2026-12-01/session=a/tracker.csv",
    "datasets/fleet/robot=pa10-01/date=2026-12-02/session=a/session.toml",
    "datasets/fleet/robot=pa10-01/date=2026-12-02/session=a/joints.csv",
    "datasets/fleet/robot=pa10-01/date=2026-12-02/session=a/tracker.csv",
    "datasets/fleet/robot=pa10-01/date=2026-12-03/session=a/session.toml",
    "datasets/fleet/robot=pa10-01/date=2026-12-03/session=a/joints.csv",
    "datasets/fleet/robot=pa10-01/date=2026-12-03/session=a/tracker.csv",
    "datasets/fleet/robot=pa10-02/date=2026-12-01/session=a/session.toml",
    "datasets/fleet/robot=pa10-02/date=2026-12-01/session=a/joints.csv",
    "datasets/fleet/robot=pa10-02/date=2026-12-01/session=a/tracker.csv",
    "datasets/fleet/robot=pa10-02/date=2026-12-02/session=a/session.toml",
    "datasets/fleet/robot=pa10-02/date=2026-12-02/session=a/joints.csv",
    "datasets/fleet/robot=pa10-02/date=2026-12-02/session=a/tracker.csv",
    "datasets/fleet/robot=pa10-02/date=2026-12-03/session=a/session.toml",
    "datasets/fleet/robot=pa10-02/date=2026-12-03/session=a/joints.csv",
    "datasets/fleet/robot=pa10-02/date=2026-12-03/session=a/tracker.csv",
];

/// The names of the bundled pipelines.
pub const PIPELINES: [&str; 10] = [
    "default",
    "paper",
    "ur10",
    "nightly",
    "points",
    "markers",
    "plan",
    "plan-ur10e",
    "real",
    "sockets",
];

/// Errors of finding a pipeline.
#[derive(Debug, thiserror::Error)]
pub enum BundledError {
    #[error(
        "{0}: no such pipeline file, and not the name of a bundled pipeline ({names}); give a pipeline file or one of those names",
        names = PIPELINES.join(", ")
    )]
    NotFound(String),
    #[error("{0}: is a folder, not a pipeline file")]
    Folder(String),
    #[error("writing the bundled pipelines to {}: {source} (set POECAL_DATA_DIR to a writable folder)", dir.display())]
    Extract {
        dir: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// The bytes of a bundled file (`pipelines/default.toml`, `datasets/models/pa10.toml`, …).
pub fn file(path: &str) -> Option<&'static [u8]> {
    FILES.iter().find(|(p, _)| *p == path).map(|(_, b)| *b)
}

/// Where `poecal run` finds pipeline `arg`: an existing file; a bundled name
/// (`pipelines/<name>.toml` of the current folder, else the extracted bundle); or
/// `pipelines/<name>.toml` of a bundled name when that file is not here. Returns the file
/// and, when it comes from the bundle, a line saying so.
pub fn resolve_pipeline(arg: &Path) -> Result<(PathBuf, Option<String>), BundledError> {
    if arg.is_file() {
        return Ok((arg.to_path_buf(), None));
    }
    let s = arg.to_string_lossy();
    if arg.is_dir() {
        return Err(BundledError::Folder(s.into_owned()));
    }
    let name = PIPELINES
        .iter()
        .find(|n| s == **n || s == format!("pipelines/{n}.toml") || s == format!("./pipelines/{n}.toml"));
    let Some(name) = name else {
        return Err(BundledError::NotFound(s.into_owned()));
    };
    let local = PathBuf::from("pipelines").join(format!("{name}.toml"));
    if local.is_file() {
        return Ok((local, None));
    }
    let dir = extract()?;
    let cwd = std::env::current_dir()
        .map(|d| d.display().to_string())
        .unwrap_or_else(|_| ".".into());
    let note = format!(
        "{} is not in {cwd}: running the bundled pipeline '{name}' from {} (its sessions and models are there too)",
        local.display(),
        dir.display()
    );
    Ok((dir.join(local), Some(note)))
}

/// The folder the bundle is extracted to (see the module documentation).
pub fn data_dir() -> PathBuf {
    let env = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty()).map(PathBuf::from);
    let base = env("POECAL_DATA_DIR")
        .or_else(|| env("XDG_DATA_HOME").map(|d| d.join("poecal")))
        .or_else(|| env("HOME").map(|h| h.join(".local/share/poecal")))
        .unwrap_or_else(|| std::env::temp_dir().join("poecal"));
    let mut h = poecal::io::hash::FNV_OFFSET;
    for (p, b) in FILES {
        h = poecal::io::hash::fnv1a(p.as_bytes(), h);
        h = poecal::io::hash::fnv1a(b, h);
    }
    base.join(format!("bundled-{}-{:08x}", env!("CARGO_PKG_VERSION"), h as u32))
}

/// Writes the bundle out (once) and returns its folder.
pub fn extract() -> Result<PathBuf, BundledError> {
    let dir = data_dir();
    if dir.join(".complete").is_file() {
        return Ok(dir);
    }
    let err = |source| BundledError::Extract {
        dir: dir.clone(),
        source,
    };
    let parent = dir.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(err)?;
    let tmp = parent.join(format!(
        ".{}.tmp-{}",
        dir.file_name().map(|n| n.to_string_lossy()).unwrap_or_default(),
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&tmp);
    let written = (|| -> std::io::Result<()> {
        for (p, bytes) in FILES {
            let f = tmp.join(p);
            if let Some(d) = f.parent() {
                std::fs::create_dir_all(d)?;
            }
            std::fs::write(&f, bytes)?;
        }
        std::fs::write(tmp.join(".complete"), env!("CARGO_PKG_VERSION"))
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(err(e));
    }
    if let Err(e) = std::fs::rename(&tmp, &dir) {
        let _ = std::fs::remove_dir_all(&tmp);
        // Another process extracted it first.
        if !dir.join(".complete").is_file() {
            return Err(err(e));
        }
    }
    Ok(dir)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_bundled_pipeline_finds_its_session_and_model_in_the_bundle() {
        for name in PIPELINES {
            let path = format!("pipelines/{name}.toml");
            let text = std::str::from_utf8(file(&path).unwrap()).unwrap();
            let p = poecal::pipeline::spec::parse(text, &path).unwrap();
            let session = normalise(&format!("pipelines/{}", p.session));
            let s: poecal::ingest::SessionFile =
                toml::from_str(std::str::from_utf8(file(&session).expect(&session)).unwrap()).unwrap();
            let dir = session.rsplit_once('/').unwrap().0;
            let mut files = vec![&s.model];
            files.extend(s.joints.as_ref().map(|j| &j.path));
            files.extend(s.tracker.as_ref().map(|t| &t.path));
            files.extend(s.cell.as_ref());
            for f in files {
                let f = normalise(&format!("{dir}/{f}"));
                assert!(file(&f).is_some(), "{name}: {f} is not bundled");
            }
        }
    }

    #[test]
    fn every_pipeline_of_the_repository_is_bundled() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("pipelines");
        for e in std::fs::read_dir(dir).unwrap() {
            let name = e.unwrap().file_name().to_string_lossy().replace(".toml", "");
            assert!(
                PIPELINES.contains(&name.as_str()),
                "pipelines/{name}.toml is not in PIPELINES"
            );
        }
    }

    fn normalise(p: &str) -> String {
        let mut out: Vec<&str> = Vec::new();
        for c in p.split('/') {
            match c {
                ".." => {
                    out.pop();
                }
                "." | "" => {}
                c => out.push(c),
            }
        }
        out.join("/")
    }
}
