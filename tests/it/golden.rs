//! The tables of the default, paper and nightly pipelines on the bundled data, byte for
//! byte: every table's content hash against `tests/fixtures/golden_tables.toml`. A refactor
//! must leave them identical; a deliberate change regenerates the fixture with
//! `POECAL_BLESS=1 cargo test --release --test it golden::` (and the commit says why).

use crate::common::{poecal, root, s, tmp};

use poecal::catalog::hash_file;
use std::collections::BTreeMap;
use std::path::Path;

fn hashes_flat(dir: &Path) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.extension().is_some_and(|x| x == "parquet") {
            let name = p.file_stem().unwrap().to_string_lossy().into_owned();
            m.insert(name, hash_file(&p).unwrap());
        }
    }
    m
}

/// Part files of a fleet dataset, except the sessions table (wall times) and work folders.
fn hashes_dataset(out: &Path) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    let mut stack = vec![out.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            let rel = p.strip_prefix(out).unwrap().to_string_lossy().into_owned();
            if rel.starts_with("_runs") || rel.starts_with("sessions") {
                continue;
            }
            if p.is_dir() {
                stack.push(p);
            } else if rel.ends_with(".parquet") {
                m.insert(rel, hash_file(&p).unwrap());
            }
        }
    }
    m
}

fn copy_fleet(dst: &Path) {
    let model = root().join("datasets/models/pa10.toml");
    for sref in poecal::fleet::discover(&root().join("datasets/fleet")).unwrap() {
        let rel = sref.dir.strip_prefix(root().join("datasets/fleet")).unwrap();
        let to = dst.join(rel);
        std::fs::create_dir_all(&to).unwrap();
        for e in std::fs::read_dir(&sref.dir).unwrap().flatten() {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
        let p = to.join("session.toml");
        let text = std::fs::read_to_string(&p)
            .unwrap()
            .replace("../../../../models/pa10.toml", s(&model));
        std::fs::write(&p, text).unwrap();
    }
}

#[test]
fn pipeline_tables_match_the_golden_hashes() {
    let d = tmp("golden");
    let mut now: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    for (name, pipeline) in [
        ("default", "pipelines/default.toml"),
        ("paper", "pipelines/paper.toml"),
    ] {
        let out = d.join(name);
        let (ok, _, e) = poecal(&["run", pipeline, "--out", s(&out), "--rerun", "off", "-q"]);
        assert!(ok, "{e}");
        now.insert(name.into(), hashes_flat(&out));
    }
    copy_fleet(&d.join("fleet"));
    let out = d.join("nightly");
    let (ok, _, e) = poecal(&[
        "run",
        "pipelines/nightly.toml",
        "--sessions",
        s(&d.join("fleet")),
        "--out",
        s(&out),
        "-q",
    ]);
    assert!(ok, "{e}");
    now.insert("nightly".into(), hashes_dataset(&out));
    let fixture = root().join("tests/fixtures/golden_tables.toml");
    if std::env::var_os("POECAL_BLESS").is_some() {
        let mut text = String::from(
            "# Content hashes (poecal's content hash, poecal::catalog::hash_file) of every table the default, paper and\n\
             # nightly pipelines write on the bundled data. tests/it/golden.rs reruns the pipelines and compares.\n\
             # A change here must be deliberate: regenerate with POECAL_BLESS=1 cargo test --release --test it golden::\n\
             # and say in the commit why the tables changed.\n",
        );
        text.push_str(&toml::to_string(&now).unwrap());
        std::fs::write(&fixture, text).unwrap();
        return;
    }
    let golden: BTreeMap<String, BTreeMap<String, String>> =
        toml::from_str(&std::fs::read_to_string(&fixture).unwrap()).unwrap();
    let mut diffs = Vec::new();
    for (run, tables) in &golden {
        for (t, h) in tables {
            match now.get(run).and_then(|m| m.get(t)) {
                Some(x) if x == h => {}
                Some(x) => diffs.push(format!("{run}/{t}: {x} (golden {h})")),
                None => diffs.push(format!("{run}/{t}: not written")),
            }
        }
    }
    for (run, tables) in &now {
        for t in tables.keys() {
            if !golden.get(run).is_some_and(|g| g.contains_key(t)) {
                diffs.push(format!("{run}/{t}: new table, not in the fixture"));
            }
        }
    }
    assert!(
        diffs.is_empty(),
        "{} tables differ:\n{}",
        diffs.len(),
        diffs.join("\n")
    );
}
