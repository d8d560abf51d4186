//! The manual against the code, so that it cannot drift:
//! - every Rust file under `src/` is named in `docs/architecture.md`;
//! - every `poecal <command> [<sub>]` (and `cargo run --release -- <command>`) shown in
//!   README.md and docs/*.md exists (`--help` succeeds), with the flags shown;
//! - every relative link of README.md, CHANGELOG.md and docs/*.md, and every repository path
//!   shown in code in README.md and docs/*.md, points at a file that exists;
//! - the README's shown outputs (the default run, the tour, run as written) and every output
//!   block marked `<!-- checked by tests/it/docs.rs: output of poecal … -->` are what the
//!   commands print (run times masked).
//!
//! Failures name the file and line of the stale text.

use crate::common::{poecal, root, s, tmp};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Links to pages that another branch adds (checked as soon as the file exists).
/// `docs/ros2-bags.md` is written on the ROS 2 bag branch: remove it from here once merged.
const PENDING: &[&str] = &["docs/ros2-bags.md"];

/// A markdown page: its path relative to the repository root and its text.
struct Page {
    rel: String,
    text: String,
}

fn page(rel: &str) -> Page {
    let text = std::fs::read_to_string(root().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"));
    Page {
        rel: rel.to_string(),
        text,
    }
}

/// README.md and every docs/*.md (the manual; CHANGELOG.md is history and only link-checked).
fn manual() -> Vec<Page> {
    let mut names: Vec<String> = std::fs::read_dir(root().join("docs"))
        .expect("docs/")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".md"))
        .collect();
    names.sort();
    let mut pages = vec![page("README.md")];
    pages.extend(names.iter().map(|n| page(&format!("docs/{n}"))));
    pages
}

/// 1-based line of byte offset `at` in `text`.
fn line_of(text: &str, at: usize) -> usize {
    text[..at].matches('\n').count() + 1
}

/// The code of a page: every line of a fenced block, and every inline `code` span outside
/// them (a span may run over a line break, not over a blank line), each with its line.
fn code(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut in_fence = false;
    let mut prose = String::new();
    let mut prose_start = 0;
    fn flush(prose: &mut String, start: usize, out: &mut Vec<(usize, String)>) {
        let b: Vec<(usize, char)> = prose.char_indices().collect();
        let mut open: Option<usize> = None;
        for &(i, c) in &b {
            if c != '`' {
                continue;
            }
            match open {
                None => open = Some(i + 1),
                Some(o) => {
                    let span = &prose[o..i];
                    if !span.is_empty() && !span.contains("\n\n") {
                        out.push((start + prose[..o].matches('\n').count(), span.replace('\n', " ")));
                    }
                    open = None;
                }
            }
        }
        prose.clear();
    }
    for (k, line) in text.lines().enumerate() {
        let n = k + 1;
        if line.trim_start().starts_with("```") {
            if !in_fence {
                flush(&mut prose, prose_start, &mut out);
            }
            in_fence = !in_fence;
            continue;
        }
        if in_fence {
            out.push((n, line.to_string()));
        } else {
            if line.trim().is_empty() {
                flush(&mut prose, prose_start, &mut out);
                continue;
            }
            if prose.is_empty() {
                prose_start = n;
            }
            prose.push_str(line);
            prose.push('\n');
        }
    }
    flush(&mut prose, prose_start, &mut out);
    out
}

/// The fenced block that follows the marker `<!-- checked by tests/it/docs.rs: NAME -->`:
/// (line of its first line, its text).
fn checked_block(p: &Page, name: &str) -> (usize, String) {
    let marker = format!("<!-- checked by tests/it/docs.rs: {name} -->");
    let at = p
        .text
        .find(&marker)
        .unwrap_or_else(|| panic!("{}: no marker '{marker}'", p.rel));
    let fence = p.text[at..].find("```").expect("fence") + at;
    let body = p.text[fence..].find('\n').expect("fence line") + fence + 1;
    let end = p.text[body..].find("```").expect("closing fence") + body;
    (line_of(&p.text, body), p.text[body..end].to_string())
}

/// Every .rs file under `dir`, as paths relative to the repository root.
fn rust_files(dir: &Path, out: &mut Vec<String>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            let rel = p
                .strip_prefix(root())
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/");
            out.push(rel);
        }
    }
}

/// The module path of `src/a/b.rs` (`a::b`; `src/a/mod.rs` is `a`).
fn module_path(rel: &str) -> String {
    let m = rel.trim_start_matches("src/").trim_end_matches(".rs");
    let m = m.strip_suffix("/mod").unwrap_or(m);
    m.replace('/', "::")
}

#[test]
fn every_module_under_src_is_named_in_the_architecture_page() {
    let arch = page("docs/architecture.md");
    let mut files = Vec::new();
    rust_files(&root().join("src"), &mut files);
    assert!(files.len() > 50, "found only {} files under src/", files.len());
    let missing: Vec<String> = files
        .iter()
        .filter(|f| {
            let m = module_path(f);
            !arch.text.contains(&format!("`{f}`")) && !arch.text.contains(&format!("`{m}`"))
        })
        .map(|f| format!("{f} (module {})", module_path(f)))
        .collect();
    assert!(
        missing.is_empty(),
        "docs/architecture.md does not name these files under src/ (add each to the module map, as `src/…rs`):\n  {}",
        missing.join("\n  ")
    );
}

/// A command shown in the manual: where, the words after `poecal`, the flags shown.
struct Shown {
    at: String,
    words: Vec<String>,
    flags: Vec<String>,
}

/// The commands of one piece of code: a fenced line (with its continuation lines already
/// joined) or an inline span. Only a command at the start (after an optional `$ `), or after
/// `&&`, counts: prose inside an error message does not.
fn commands_in(code: &str) -> Vec<(Vec<String>, Vec<String>)> {
    let mut out = Vec::new();
    for part in code.split("&&") {
        let t = part.trim().trim_start_matches("$ ").trim_start();
        let rest = if let Some(r) = t.strip_prefix("poecal ") {
            r
        } else if let Some(r) = t.strip_prefix("cargo run --release -- ") {
            r
        } else {
            continue;
        };
        let toks: Vec<&str> = rest.split_whitespace().collect();
        let word = |x: &str| {
            !x.is_empty() && x.chars().all(|c| c.is_ascii_lowercase() || c == '-') && !x.starts_with('-')
        };
        let Some(first) = toks.first().filter(|x| word(x)) else {
            continue;
        };
        let mut words = vec![first.to_string()];
        if matches!(*first, "bench" | "model") {
            if let Some(sub) = toks.get(1).filter(|x| word(x)) {
                words.push(sub.to_string());
            }
        }
        let flags = toks
            .iter()
            .filter_map(|x| {
                let x = x.trim_start_matches(['[', '(']);
                let x = x.split(['=', ']', ')', ',']).next().unwrap_or("");
                (x.starts_with("--") && x.len() > 2).then(|| x.to_string())
            })
            .collect();
        out.push((words, flags));
    }
    out
}

fn shown_commands() -> Vec<Shown> {
    let mut shown = Vec::new();
    for p in manual() {
        let mut pending: Option<(usize, String)> = None;
        for (n, c) in code(&p.text) {
            // Join a fenced line ending in `\` with the lines that continue it.
            let (n, c) = match pending.take() {
                Some((n0, mut acc)) => {
                    acc.push(' ');
                    acc.push_str(c.trim());
                    (n0, acc)
                }
                None => (n, c),
            };
            if let Some(head) = c.strip_suffix('\\') {
                pending = Some((n, head.to_string()));
                continue;
            }
            for (words, flags) in commands_in(&c) {
                shown.push(Shown {
                    at: format!("{}:{n}", p.rel),
                    words,
                    flags,
                });
            }
        }
    }
    shown
}

#[test]
fn every_command_shown_in_the_manual_exists_with_its_flags() {
    let shown = shown_commands();
    assert!(
        shown.iter().any(|c| c.words == ["run"]) && shown.iter().any(|c| c.words == ["model", "from-urdf"]),
        "the command scan found too little: {} commands",
        shown.len()
    );
    let mut help: BTreeMap<Vec<String>, Result<String, String>> = BTreeMap::new();
    let mut stale = Vec::new();
    for c in &shown {
        let h = help.entry(c.words.clone()).or_insert_with(|| {
            let mut args: Vec<&str> = c.words.iter().map(|w| w.as_str()).collect();
            args.push("--help");
            let (ok, so, se) = poecal(&args);
            if ok { Ok(so) } else { Err(format!("{so}{se}")) }
        });
        match h {
            Err(e) => stale.push(format!(
                "{}: `poecal {} --help` fails: {}",
                c.at,
                c.words.join(" "),
                e.lines().next().unwrap_or("")
            )),
            Ok(text) => {
                for f in &c.flags {
                    let known = text
                        .split(|ch: char| !(ch.is_ascii_alphanumeric() || ch == '-'))
                        .any(|w| w == f);
                    if !known {
                        stale.push(format!(
                            "{}: `poecal {}` has no flag {f}",
                            c.at,
                            c.words.join(" ")
                        ));
                    }
                }
            }
        }
    }
    assert!(
        stale.is_empty(),
        "stale commands in the manual:\n  {}",
        stale.join("\n  ")
    );
}

/// Relative links `[text](target)` of a page: (line, target without its #anchor).
fn links(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(k) = text[from..].find("](") {
        let start = from + k + 2;
        let Some(len) = text[start..].find(')') else { break };
        let target = text[start..start + len].trim();
        let target = target.split_whitespace().next().unwrap_or("");
        let external = target.contains("://") || target.starts_with("mailto:") || target.starts_with('#');
        if !external && !target.is_empty() {
            let t = target.split('#').next().unwrap_or("").to_string();
            out.push((line_of(text, start), t));
        }
        from = start + len;
    }
    out
}

#[test]
fn every_relative_link_points_at_a_file() {
    let mut pages = manual();
    pages.push(page("CHANGELOG.md"));
    let mut broken = Vec::new();
    let mut count = 0;
    for p in &pages {
        let dir = Path::new(&p.rel).parent().unwrap_or(Path::new("")).to_path_buf();
        for (n, t) in links(&p.text) {
            count += 1;
            let target = root().join(&dir).join(&t);
            let rel = normalise(&dir.join(&t));
            if !target.exists() && !PENDING.contains(&rel.as_str()) {
                broken.push(format!("{}:{n}: link to '{t}': no such file ({rel})", p.rel));
            }
        }
    }
    assert!(count > 20, "found only {count} links");
    assert!(broken.is_empty(), "broken links:\n  {}", broken.join("\n  "));
}

/// `docs/../README.md` → `README.md`.
fn normalise(p: &Path) -> String {
    let mut parts: Vec<String> = Vec::new();
    for c in p.components() {
        match c {
            std::path::Component::ParentDir => {
                parts.pop();
            }
            std::path::Component::CurDir => {}
            c => parts.push(c.as_os_str().to_string_lossy().into_owned()),
        }
    }
    parts.join("/")
}

/// Repository paths named in a piece of code: tokens under src/, tests/, pipelines/,
/// datasets/, schemas/, deploy/, docs/ or fuzz/, without placeholders.
fn repo_paths(code: &str) -> Vec<String> {
    const ROOTS: [&str; 8] = [
        "src/",
        "tests/",
        "pipelines/",
        "datasets/",
        "schemas/",
        "deploy/",
        "docs/",
        "fuzz/",
    ];
    code.split(|c: char| c.is_whitespace() || "()[]\"'=,`|".contains(c))
        .filter(|t| ROOTS.iter().any(|r| t.starts_with(r)))
        .filter(|t| !t.contains(['<', '*', '{', '…', '$']) && !t.contains("NAME") && !t.contains("::"))
        .map(|t| {
            // `file.urdf:342:` and trailing punctuation.
            let t = t.trim_end_matches([':', '.', ';', ',']);
            let t = match t.rsplit_once(':') {
                Some((a, b)) if b.chars().all(|c| c.is_ascii_digit()) => a,
                _ => t,
            };
            t.trim_end_matches([':', '.', ';', ',']).to_string()
        })
        .collect()
}

#[test]
fn every_repository_path_shown_in_the_manual_exists() {
    let mut missing = Vec::new();
    let mut count = 0;
    for p in manual() {
        for (n, c) in code(&p.text) {
            for path in repo_paths(&c) {
                count += 1;
                if !root().join(&path).exists() && !PENDING.contains(&path.as_str()) {
                    missing.push(format!("{}:{n}: `{path}` does not exist", p.rel));
                }
            }
        }
    }
    assert!(count > 100, "found only {count} paths");
    assert!(
        missing.is_empty(),
        "stale paths in the manual:\n  {}",
        missing.join("\n  ")
    );
}

/// Run times, which vary, masked: every `in 0.66 s` (or `0.232 s`) becomes `in <t> s`.
fn mask_time(line: &str) -> String {
    let mut out = String::new();
    let mut rest = line;
    while let Some(k) = rest.find(" in ") {
        out.push_str(&rest[..k + 4]);
        rest = &rest[k + 4..];
        let n = rest
            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .unwrap_or(rest.len());
        if n > 0 && rest[n..].starts_with(" s") {
            out.push_str("<t>");
            rest = &rest[n..];
        }
    }
    out.push_str(rest);
    out
}

/// Compares a README block with what a run printed, line by line (times masked).
fn same_output(readme: &Page, first_line: usize, shown: &str, printed: &str) {
    let shown: Vec<String> = shown.lines().map(mask_time).collect();
    let printed: Vec<String> = printed.lines().map(mask_time).collect();
    for (k, (a, b)) in shown.iter().zip(&printed).enumerate() {
        assert_eq!(
            a,
            b,
            "{}:{}: the shown output is stale: the run printed\n{b}\n(whole output:\n{})",
            readme.rel,
            first_line + k,
            printed.join("\n")
        );
    }
    assert_eq!(
        shown.len(),
        printed.len(),
        "{}:{first_line}: the shown output has {} lines, the run printed {}:\n{}",
        readme.rel,
        shown.len(),
        printed.len(),
        printed.join("\n")
    );
}

#[test]
fn the_readmes_default_run_is_what_the_binary_prints() {
    let readme = page("README.md");
    let (line, shown) = checked_block(&readme, "default-run");
    let d = tmp("docs-default-run");
    let out = d.join("out/default");
    let (ok, so, se) = poecal(&["run", "--out", s(&out)]);
    assert!(ok, "{so}{se}");
    let printed = so.replace(&format!("{}/", s(&d)), "");
    same_output(&readme, line, &shown, &printed);
    // "A second `run` skips every stage …; `--set select.index=O1` reruns … (4 of 10 stages)."
    let claim = readme
        .text
        .find("A second `run` skips every stage")
        .expect("README: the rerun claim");
    let at = format!("README.md:{}", line_of(&readme.text, claim));
    let (ok, so, se) = poecal(&["run", "--out", s(&out), "--rerun", "off"]);
    assert!(
        ok && so.contains("0 ran, 10 skipped (unchanged)"),
        "{at}: a second run printed\n{so}{se}"
    );
    let (ok, so, se) = poecal(&[
        "run",
        "--out",
        s(&out),
        "--rerun",
        "off",
        "--set",
        "select.index=O1",
    ]);
    assert!(
        ok && so.contains("4 ran, 6 skipped"),
        "{at}: --set select.index=O1 printed\n{so}{se}"
    );
}

#[test]
fn the_readmes_tour_runs_as_written() {
    let readme = page("README.md");
    let (_, script) = checked_block(&readme, "tour");
    let (line, shown) = checked_block(&readme, "tour-run");
    // A scratch folder that looks like the repository root to the tour's first line, and
    // `poecal` on the PATH.
    let d = tmp("docs-tour");
    let bin = d.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    std::os::unix::fs::symlink(env!("CARGO_BIN_EXE_poecal"), bin.join("poecal")).unwrap();
    std::os::unix::fs::symlink(root().join("datasets"), d.join("datasets")).unwrap();
    let path = format!("{}:{}", s(&bin), std::env::var("PATH").unwrap_or_default());
    let o = Command::new("bash")
        .args(["-e", "-c", &script])
        .current_dir(&d)
        .env("PATH", path)
        .output()
        .expect("run bash");
    let (so, se) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert!(
        o.status.success(),
        "README.md: the tour's commands failed:\n{so}{se}"
    );
    let start = so
        .find("\npipeline ")
        .map(|i| i + 1)
        .expect("the run's first line");
    let end = so[start..]
        .find("  report: ")
        .map(|i| start + i)
        .expect("the run's report line");
    let end = so[end..].find('\n').map_or(so.len(), |i| end + i + 1);
    same_output(&readme, line, &shown, &so[start..end]);
    assert!(
        d.join("tour/robot_calibrated.urdf").exists(),
        "the tour wrote no calibrated URDF"
    );
}

/// A line of output as the manual shows it: times masked, a log line's ` INFO ` prefix and
/// the output folder after `tables in ` / `report: ` / `plan: ` left out.
fn comparable(line: &str) -> String {
    let l = line.strip_prefix(" INFO ").unwrap_or(line);
    let mut l = mask_time(l);
    for key in ["tables in ", "report: ", "plan: "] {
        if let Some(k) = l.find(key) {
            l.truncate(k + key.len());
        }
    }
    l.trim_end().to_string()
}

/// Runs one marked command in scratch folder `d`: arguments `out/…` become `d/out/…`; `run`
/// without `--out` writes to `d/out-K` with `--rerun off`, `plan` without `--out` to `d/out-K`.
/// Returns what it printed, stdout then stderr.
fn run_marked(d: &Path, k: usize, at: &str, cmd: &str) -> String {
    let mut a: Vec<String> = cmd
        .split_whitespace()
        .map(|x| {
            if x.starts_with("out/") {
                s(&d.join(x)).to_string()
            } else {
                x.to_string()
            }
        })
        .collect();
    let has_out = a.iter().any(|x| x == "--out");
    let out = s(&d.join(format!("out-{k}"))).to_string();
    match a.first().map(|x| x.as_str()) {
        Some("run") if !has_out => a.extend(["--out".into(), out, "--rerun".into(), "off".into()]),
        Some("run") => a.extend(["--rerun".into(), "off".into()]),
        Some("plan") if !has_out => a.extend(["--out".into(), out]),
        _ => {}
    }
    let args: Vec<&str> = a.iter().map(|x| x.as_str()).collect();
    let (ok, so, se) = poecal(&args);
    assert!(ok, "{at}: `poecal {cmd}` failed:\n{so}{se}");
    format!("{so}{se}")
}

/// Blocks marked `<!-- checked by tests/it/docs.rs: output of poecal ARGS[; poecal ARGS…] -->` in
/// README.md and docs/*.md: the commands are run in order in a scratch folder (see
/// [`run_marked`]) and every line shown must be among the lines they printed.
#[test]
fn every_marked_output_is_what_the_command_prints() {
    const MARK: &str = "<!-- checked by tests/it/docs.rs: output of poecal ";
    let d = tmp("docs-outputs");
    let mut checked = 0;
    let mut stale = Vec::new();
    for p in manual() {
        let mut from = 0;
        while let Some(k) = p.text[from..].find(MARK) {
            let at = from + k;
            let end = p.text[at..].find("-->").expect("marker end") + at;
            let cmds: Vec<String> = p.text[at + MARK.len()..end]
                .split("; poecal ")
                .map(|c| c.split_whitespace().collect::<Vec<_>>().join(" "))
                .collect();
            from = end;
            let fence = p.text[end..].find("```").expect("fence") + end;
            let body = p.text[fence..].find('\n').expect("fence line") + fence + 1;
            let stop = p.text[body..].find("```").expect("closing fence") + body;
            let first = line_of(&p.text, body);
            let where_ = format!("{}:{first}", p.rel);
            let printed: Vec<String> = cmds
                .iter()
                .enumerate()
                .map(|(i, c)| run_marked(&d, checked * 10 + i, &where_, c))
                .collect::<Vec<_>>()
                .join("\n")
                .lines()
                .map(comparable)
                .collect();
            for (i, line) in p.text[body..stop].lines().enumerate() {
                let want = comparable(line);
                let shown_cmd = line.trim_start().starts_with("$ poecal");
                if !want.trim().is_empty() && !shown_cmd && !printed.contains(&want) {
                    stale.push(format!(
                        "{}:{}: `poecal {}` no longer prints\n    {line}",
                        p.rel,
                        first + i,
                        cmds.join("; poecal ")
                    ));
                }
            }
            checked += 1;
        }
    }
    assert!(checked >= 5, "only {checked} marked outputs found");
    assert!(
        stale.is_empty(),
        "stale outputs in the manual:\n  {}",
        stale.join("\n  ")
    );
}

#[test]
fn the_scanners_see_what_they_should() {
    let c = code(
        "a `poecal run x` b\n\n```sh\npoecal bench select --pools 1,2\n```\nsee `poecal model\nto-urdf --out a`.\n",
    );
    assert_eq!(c.len(), 3, "{c:?}");
    assert_eq!(c[2], (6, "poecal model to-urdf --out a".to_string()));
    let k = commands_in(&c[1].1);
    assert_eq!(
        k,
        vec![(
            vec!["bench".to_string(), "select".to_string()],
            vec!["--pools".to_string()]
        )]
    );
    assert!(commands_in("error: x.urdf: …; poecal treats every joint").is_empty());
    assert_eq!(
        module_path("src/measurement/solve/lm.rs"),
        "measurement::solve::lm"
    );
    assert_eq!(module_path("src/select/mod.rs"), "select");
    assert_eq!(
        repo_paths("error: tests/fixtures/urdf/panda.urdf:342: joint; datasets/<set>/x, src/a.rs."),
        vec!["tests/fixtures/urdf/panda.urdf", "src/a.rs"]
    );
    assert_eq!(
        mask_time("pipeline default: 10 ran in 0.66 s; tables in out"),
        "pipeline default: 10 ran in <t> s; tables in out"
    );
    assert_eq!(
        mask_time("O2 = 0.37 in 0.232 s (6 evaluations) in out"),
        "O2 = 0.37 in <t> s (6 evaluations) in out"
    );
    assert_eq!(comparable(" INFO plan: out/plan/plan.csv (20 poses)"), "plan:");
    assert_eq!(
        links("[a](docs/x.md#y) [b](https://e.org) ![c](screens/p.png)"),
        vec![(1, "docs/x.md".to_string()), (1, "screens/p.png".to_string())]
    );
}
