//! The analyst snippets of `docs/fleet.md`, run as written: a nightly run of the bundled fleet
//! into `out/nightly` of a scratch folder, then every statement of the page's ```sql block
//! through DuckDB and its ```python block through polars and pyarrow (the Python of
//! `POECAL_PYTHON`, else `/root/.cache/poecal/py/bin/python`, else `python3`). Where that
//! Python lacks polars, pyarrow or duckdb the test says so and stops, unless
//! `POECAL_REQUIRE_PY=1` (set by `.ci/run`, which installs them).

use crate::common::{poecal, root, s, tmp};
use std::process::Command;

/// The body of the first fenced block of `lang` after `after` in the page.
fn block(readme: &str, after: &str, lang: &str) -> String {
    let start = readme.find(after).expect("docs/fleet.md anchor");
    let fence = format!("```{lang}\n");
    let b = readme[start..].find(&fence).expect("docs/fleet.md block") + start + fence.len();
    let e = readme[b..].find("```").expect("block end") + b;
    readme[b..e].to_string()
}

fn python() -> Option<String> {
    let candidates = [
        std::env::var("POECAL_PYTHON").ok(),
        Some("/root/.cache/poecal/py/bin/python".to_string()),
        Some("python3".to_string()),
    ];
    candidates.into_iter().flatten().find(|py| {
        Command::new(py)
            .args(["-c", "import polars, pyarrow, duckdb"])
            .output()
            .is_ok_and(|o| o.status.success())
    })
}

#[test]
fn the_readme_queries_run_on_a_nightly_run() {
    let Some(py) = python() else {
        assert!(
            std::env::var("POECAL_REQUIRE_PY").is_err(),
            "POECAL_REQUIRE_PY is set but no Python with polars, pyarrow and duckdb was found"
        );
        eprintln!("skipped: no Python with polars, pyarrow and duckdb (pip install polars pyarrow duckdb)");
        return;
    };
    let d = tmp("readme-queries");
    let out = d.join("out/nightly");
    let (ok, so, se) = poecal(&[
        "run",
        "pipelines/nightly.toml",
        "--sessions",
        s(&root().join("datasets/fleet")),
        "--out",
        s(&out),
        "--rerun",
        "off",
    ]);
    assert!(ok, "{so}{se}");
    let readme = std::fs::read_to_string(root().join("docs/fleet.md")).unwrap();
    let sql = block(&readme, "Analyst queries (DuckDB", "sql");
    let python_block = block(&readme, "In Python (polars", "python");
    // Each SQL statement returns rows; the Python block's frames carry the Hive columns.
    let script = format!(
        r#"
import duckdb
sql = {sql:?}
for stmt in [x for x in sql.split(";") if x.strip() and not all(l.strip().startswith("--") or not l.strip() for l in x.splitlines())]:
    rows = duckdb.sql(stmt).fetchall()
    print(len(rows), "rows:", stmt.strip().splitlines()[0])
    assert "got worse" in stmt or "lag(" in stmt or rows, stmt
{python_block}
assert drift.height == 6, drift
assert {{"robot", "date", "session"}} <= set(drift.columns), drift.columns
assert drift["robot"].to_list() == ["pa10-01"] * 3 + ["pa10-02"] * 3, drift
assert sessions.num_rows == 6 and "robot" in sessions.column_names, sessions.schema
print("python block:", drift.height, "drift rows,", sessions.num_rows, "sessions")
"#
    );
    let o = Command::new(&py)
        .arg("-c")
        .arg(&script)
        .current_dir(&d)
        .output()
        .unwrap();
    let (so, se) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert!(o.status.success(), "{so}{se}");
    assert_eq!(so.matches(" rows:").count(), 3, "{so}");
    println!("{so}");
}
