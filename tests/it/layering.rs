//! The dependency direction of `src/`, checked from the source text so it cannot drift: the
//! test reads every `.rs` file of the library (`src/lib.rs`) and the binary (`src/main.rs`)
//! by following their `mod` declarations, collects every `use` path that names a module of
//! the crate (`crate::…`, `super::…`, `self::…`, a child module) and every `crate::a::b` /
//! `super::a` path written in code, follows `pub use` re-exports to the module that defines
//! the item, and builds the module graph. Test code (`#[cfg(test)]` items and modules) is
//! left out: tests may use the simulator.
//!
//! It fails on
//! - any **cycle between modules**: an edge a::x → a::y (or below them) is an edge between
//!   the siblings x and y of their common parent; a parent and its own children may use each
//!   other (a module's facade re-exports its children, which use its shared items);
//! - any **import against the layer order** [`LIB_LAYERS`] / [`BIN_LAYERS`]: a top-level
//!   module may use its own layer and the layers below it, never one above;
//! - **clap outside `src/cli.rs`** (and `main.rs`, which parses);
//! - a **table column read by name** outside the table layer and the input parsers
//!   ([`COLUMN_READERS`]).
//!
//! The report names each offending import by file and line.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The library's layers from the bottom up. A module may import from its own layer and every
/// layer listed before it. Every top-level module of `src/lib.rs` must be listed (a new module
/// is placed here on purpose); a nested module listed here ([`COMPONENTS`]) is a unit of its
/// own, apart from its parent.
const LIB_LAYERS: &[(&str, &[&str])] = &[
    // Leaf: no poecal imports but each other. Atomic file I/O, content hashing and flock
    // locks (`io`), did-you-mean (`text`), reading hand-written text files, who runs and
    // when (`runner`), the progress listener.
    ("leaf", &["io", "num", "text", "textfile", "runner", "progress"]),
    // Math on its own: Lie groups, rigid fits, the local POE model and its file format.
    ("math", &["lie", "geometry", "model"]),
    // Table schemas, Parquet/CSV I/O validated against them, and where tables live (run
    // folders, the fleet dataset). Not the codecs of domain types (below).
    ("tables", &["schema", "table", "catalog"]),
    // Calibration science: identification, measurement kinds, observability, selection.
    (
        "science",
        &["identification", "measurement", "observability", "select"],
    ),
    // Robot description import/export (URDF, DH) and cell planning.
    ("robot", &["robot", "plan"]),
    // Log import and pose extraction.
    ("ingest", &["ingest"]),
    // The codecs: domain types (of every layer below) to tables and back.
    ("codecs", &["table::codec"]),
    // Stage kinds (typed params, ports, run functions).
    ("stages", &["stages"]),
    // Pipelines: files, graph, lock, runner.
    ("pipeline", &["pipeline"]),
    // Many sessions: history, queries, session locks.
    ("fleet", &["fleet"]),
    // Presentation: the HTML report and the Rerun viewer.
    ("presentation", &["report", "viewer"]),
    // The simulator, and the fuzz entry points (feature `fuzzing`): nothing in the library
    // may use them (test code may); the binary's `simulate` and benchmarks do.
    ("simulator", &["sim", "fuzzing"]),
];

/// Nested modules that are units of their own in the layer order: an import between one and
/// its parent is an edge like any other (the parent `table` must not use its codecs).
const COMPONENTS: &[&str] = &["table::codec"];

/// The binary's modules from the bottom up (it may use every library module).
const BIN_LAYERS: &[(&str, &[&str])] = &[
    // The embedded datasets (`datasets/`, `pipelines/`): plain bytes.
    ("data", &["bundled"]),
    // Argument types (clap derive), nothing else.
    ("cli", &["cli"]),
    // What each subcommand does.
    ("commands", &["commands"]),
];

/// Cycles allowed for now, each one strongly connected set of sibling modules with the
/// reason it is tolerated. Empty: none is. (An entry whose cycle no longer exists fails the
/// test, so the list cannot go stale.)
const ALLOWED_CYCLES: &[&[&str]] = &[];

type ModPath = Vec<String>;

#[derive(Debug, Clone)]
struct Evidence {
    file: String,
    line: usize,
    path: String,
}

#[derive(Default)]
struct Module {
    file: PathBuf,
    /// Imports: (absolute path named, evidence).
    refs: Vec<(ModPath, Evidence)>,
    /// `pub use` re-exports: visible name → absolute path.
    reexports: BTreeMap<String, ModPath>,
    /// Extern crates named (first segment of non-crate `use` paths and code paths).
    externs: Vec<(String, Evidence)>,
}

struct Crate {
    modules: BTreeMap<ModPath, Module>,
}

/// Comments, string and char literals blanked (same length, newlines kept).
fn clean(src: &str) -> String {
    let b = src.as_bytes();
    let mut out = b.to_vec();
    let mut i = 0;
    let blank = |out: &mut Vec<u8>, from: usize, to: usize| {
        for c in &mut out[from..to] {
            if *c != b'\n' {
                *c = b' ';
            }
        }
    };
    while i < b.len() {
        if b[i..].starts_with(b"//") {
            let end = b[i..].iter().position(|&c| c == b'\n').map_or(b.len(), |p| i + p);
            blank(&mut out, i, end);
            i = end;
        } else if b[i..].starts_with(b"/*") {
            let (mut depth, mut j) = (1, i + 2);
            while j < b.len() && depth > 0 {
                if b[j..].starts_with(b"/*") {
                    depth += 1;
                    j += 2;
                } else if b[j..].starts_with(b"*/") {
                    depth -= 1;
                    j += 2;
                } else {
                    j += 1;
                }
            }
            blank(&mut out, i, j);
            i = j;
        } else if b[i] == b'r'
            && (i == 0 || !is_ident(b[i - 1]))
            && matches!(b.get(i + 1), Some(b'#') | Some(b'"'))
        {
            let hashes = b[i + 1..].iter().take_while(|&&c| c == b'#').count();
            if b.get(i + 1 + hashes) != Some(&b'"') {
                i += 1;
                continue;
            }
            let mut close = vec![b'"'];
            close.extend(std::iter::repeat_n(b'#', hashes));
            let start = i + 2 + hashes;
            let end = find(&b[start..], &close).map_or(b.len(), |p| start + p + close.len());
            blank(&mut out, i, end);
            i = end;
        } else if b[i] == b'"' {
            let mut j = i + 1;
            while j < b.len() && b[j] != b'"' {
                j += if b[j] == b'\\' { 2 } else { 1 };
            }
            blank(&mut out, i, (j + 1).min(b.len()));
            i = j + 1;
        } else if b[i] == b'\'' {
            // A char literal ('x', '\n', '\u{..}') or a lifetime ('a).
            let end = if b.get(i + 1) == Some(&b'\\') {
                b[i + 2..].iter().position(|&c| c == b'\'').map(|p| i + 2 + p + 1)
            } else if b.get(i + 2) == Some(&b'\'') {
                Some(i + 3)
            } else {
                // multi-byte UTF-8 char literal
                let s = &src[i + 1..];
                s.chars()
                    .next()
                    .filter(|c| c.len_utf8() > 1 && s[c.len_utf8()..].starts_with('\''))
                    .map(|c| i + 1 + c.len_utf8() + 1)
            };
            match end {
                Some(e) => {
                    blank(&mut out, i, e);
                    i = e;
                }
                None => i += 1,
            }
        } else {
            i += 1;
        }
    }
    // Only ASCII bytes were replaced by ASCII, and multi-byte chars were either kept or
    // blanked whole (each byte to a space), so the result is valid UTF-8.
    String::from_utf8(out).expect("cleaned source is UTF-8")
}

fn is_ident(c: u8) -> bool {
    c.is_ascii_alphanumeric() || c == b'_'
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

fn line_of(text: &str, pos: usize) -> usize {
    text[..pos].bytes().filter(|&c| c == b'\n').count() + 1
}

/// The index just past the brace that closes the one at `open`.
fn matching_brace(b: &[u8], open: usize) -> usize {
    let mut depth = 0;
    for (k, &c) in b.iter().enumerate().skip(open) {
        if c == b'{' {
            depth += 1;
        } else if c == b'}' {
            depth -= 1;
            if depth == 0 {
                return k + 1;
            }
        }
    }
    b.len()
}

/// The end of the item starting at `from`: past its `;` or its closing brace, whichever
/// comes first at depth 0 (attributes before it are skipped).
fn item_end(b: &[u8], mut from: usize) -> usize {
    loop {
        while from < b.len() && b[from].is_ascii_whitespace() {
            from += 1;
        }
        if b[from..].starts_with(b"#[") {
            let mut depth = 0;
            let mut k = from + 1;
            while k < b.len() {
                match b[k] {
                    b'[' => depth += 1,
                    b']' => {
                        depth -= 1;
                        if depth == 0 {
                            break;
                        }
                    }
                    _ => {}
                }
                k += 1;
            }
            from = k + 1;
        } else {
            break;
        }
    }
    let mut k = from;
    while k < b.len() {
        match b[k] {
            b';' => return k + 1,
            b'{' => return matching_brace(b, k),
            _ => k += 1,
        }
    }
    b.len()
}

/// `#[cfg(test)]` items blanked out.
fn strip_test_items(code: &str) -> String {
    let mut b = code.as_bytes().to_vec();
    let mut from = 0;
    while let Some(p) = find(&b[from..], b"#[cfg(test)]") {
        let at = from + p;
        let end = item_end(&b, at + "#[cfg(test)]".len());
        for c in &mut b[at..end] {
            if *c != b'\n' {
                *c = b' ';
            }
        }
        from = end;
    }
    String::from_utf8(b).expect("ASCII edits keep UTF-8")
}

/// Identifier tokens and punctuation of a `use` tree.
fn use_tokens(s: &str) -> Vec<String> {
    let b = s.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if is_ident(c) {
            let j = i + b[i..].iter().take_while(|&&c| is_ident(c)).count();
            out.push(s[i..j].to_string());
            i = j;
        } else if b[i..].starts_with(b"::") {
            out.push("::".into());
            i += 2;
        } else if matches!(c, b'{' | b'}' | b',' | b'*') {
            out.push((c as char).to_string());
            i += 1;
        } else {
            i += 1;
        }
    }
    out
}

/// The paths of a `use` tree: (segments, visible name or None for globs).
fn parse_use_tree(
    toks: &[String],
    i: &mut usize,
    prefix: &[String],
    out: &mut Vec<(Vec<String>, Option<String>)>,
) {
    let mut path = prefix.to_vec();
    loop {
        match toks.get(*i).map(String::as_str) {
            Some("{") => {
                *i += 1;
                loop {
                    if toks.get(*i).map(String::as_str) == Some("}") {
                        *i += 1;
                        return;
                    }
                    parse_use_tree(toks, i, &path, out);
                    match toks.get(*i).map(String::as_str) {
                        Some(",") => *i += 1,
                        Some("}") => {
                            *i += 1;
                            return;
                        }
                        _ => return,
                    }
                }
            }
            Some("*") => {
                *i += 1;
                out.push((path, None));
                return;
            }
            Some("::") => *i += 1,
            Some(t) if t != "," && t != "}" => {
                if t == "as" {
                    *i += 1;
                    let name = toks.get(*i).cloned();
                    *i += 1;
                    out.push((path, name));
                    return;
                }
                path.push(t.to_string());
                *i += 1;
                if toks.get(*i).map(String::as_str) != Some("::") {
                    if toks.get(*i).map(String::as_str) == Some("as") {
                        continue;
                    }
                    let mut p = path;
                    let name = p.last().cloned();
                    if p.last().map(String::as_str) == Some("self") {
                        p.pop();
                    }
                    let name = if name.as_deref() == Some("self") {
                        p.last().cloned()
                    } else {
                        name
                    };
                    out.push((p, name));
                    return;
                }
            }
            _ => {
                out.push((path, None));
                return;
            }
        }
    }
}

/// Where `mod name;` declared in `file` (module `modpath`) lives.
fn child_file(file: &Path, name: &str) -> Option<PathBuf> {
    let stem = file.file_stem()?.to_str()?;
    let dir = file.parent()?;
    let dir = if matches!(stem, "mod" | "lib" | "main") {
        dir.to_path_buf()
    } else {
        dir.join(stem)
    };
    [dir.join(format!("{name}.rs")), dir.join(name).join("mod.rs")]
        .into_iter()
        .find(|p| p.exists())
}

fn rel(file: &Path) -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    file.strip_prefix(root).unwrap_or(file).display().to_string()
}

/// Reads a module body (the file's cleaned text between `from..to`), recursing into
/// inline and file modules.
fn read_module(krate: &mut Crate, file: &Path, text: &str, span: (usize, usize), path: ModPath) {
    let b = text.as_bytes();
    let (start, stop) = span;
    let mut own = text[..stop].to_string().into_bytes();
    // Inline and file modules declared in this body.
    let mut k = start;
    let mut children: Vec<(String, Option<(usize, usize)>)> = Vec::new();
    while k < stop {
        if b[k..].starts_with(b"mod")
            && (k == 0 || !is_ident(b[k - 1]))
            && b.get(k + 3).is_some_and(|c| c.is_ascii_whitespace())
        {
            let mut j = k + 3;
            while b[j].is_ascii_whitespace() {
                j += 1;
            }
            let n = b[j..].iter().take_while(|&&c| is_ident(c)).count();
            let name = text[j..j + n].to_string();
            let mut e = j + n;
            while b[e].is_ascii_whitespace() {
                e += 1;
            }
            if b[e] == b';' {
                children.push((name, None));
                k = e + 1;
            } else if b[e] == b'{' {
                let close = matching_brace(b, e);
                children.push((name, Some((e + 1, close - 1))));
                for c in &mut own[e..close] {
                    if *c != b'\n' {
                        *c = b' ';
                    }
                }
                k = close;
            } else {
                k = e;
            }
        } else {
            k += 1;
        }
    }
    let own = String::from_utf8(own).expect("ASCII edits keep UTF-8");
    let mut m = Module {
        file: file.to_path_buf(),
        ..Default::default()
    };
    scan_body(&own, (start, stop), &path, file, &mut m, &children);
    krate.modules.insert(path.clone(), m);
    for (name, inline) in children {
        let mut child = path.clone();
        child.push(name.clone());
        match inline {
            Some(span) => read_module(krate, file, text, span, child),
            None => {
                let f = child_file(file, &name)
                    .unwrap_or_else(|| panic!("{}: mod {name}; has no file", rel(file)));
                let src = std::fs::read_to_string(&f).expect("readable source");
                let t = strip_test_items(&clean(&src));
                let len = t.len();
                read_module(krate, &f, &t, (0, len), child);
            }
        }
    }
}

/// Absolute form of a path written in module `here`; None for extern crates.
fn absolute(seg: &[String], here: &ModPath, children: &BTreeSet<String>) -> Option<ModPath> {
    let first = seg.first()?;
    match first.as_str() {
        "crate" => Some(seg[1..].to_vec()),
        "self" => Some(here.iter().chain(&seg[1..]).cloned().collect()),
        "super" => {
            let mut base = here.clone();
            let mut i = 0;
            while seg.get(i).map(String::as_str) == Some("super") {
                base.pop();
                i += 1;
            }
            Some(base.into_iter().chain(seg[i..].iter().cloned()).collect())
        }
        c if children.contains(c) => Some(here.iter().chain(seg).cloned().collect()),
        _ => None,
    }
}

fn scan_body(
    text: &str,
    span: (usize, usize),
    here: &ModPath,
    file: &Path,
    m: &mut Module,
    children: &[(String, Option<(usize, usize)>)],
) {
    let b = text.as_bytes();
    let kids: BTreeSet<String> = children.iter().map(|c| c.0.clone()).collect();
    let ev = |pos: usize, path: String| Evidence {
        file: rel(file),
        line: line_of(text, pos),
        path,
    };
    let mut in_use = vec![false; b.len()];
    // `use` declarations.
    let mut k = span.0;
    while k < span.1 {
        if b[k..].starts_with(b"use")
            && (k == 0 || !is_ident(b[k - 1]))
            && b.get(k + 3).is_some_and(|c| c.is_ascii_whitespace())
        {
            let end = k + b[k..].iter().position(|&c| c == b';').unwrap_or(0);
            let before = text[span.0..k].trim_end();
            let public = before.ends_with("pub")
                || before.ends_with(')') && {
                    let open = before.rfind("pub(");
                    open.is_some_and(|o| !before[o..].contains('\n'))
                };
            let toks = use_tokens(&text[k + 3..end]);
            let mut paths = Vec::new();
            let mut i = 0;
            parse_use_tree(&toks, &mut i, &[], &mut paths);
            for (seg, name) in paths {
                let shown = seg.join("::");
                match absolute(&seg, here, &kids) {
                    Some(abs) => {
                        if public && let Some(n) = name {
                            m.reexports.insert(n, abs.clone());
                        }
                        m.refs.push((abs, ev(k, shown)));
                    }
                    None => {
                        if let Some(f) = seg.first() {
                            m.externs.push((f.clone(), ev(k, shown)));
                        }
                    }
                }
            }
            for f in &mut in_use[k..=end] {
                *f = true;
            }
            k = end + 1;
        } else {
            k += 1;
        }
    }
    // Paths in code: `crate::a::b`, `super::a`, and extern crate roots `x::`.
    let mut k = span.0;
    while k < span.1 {
        if in_use[k] || !is_ident(b[k]) || (k > 0 && (is_ident(b[k - 1]) || b[k - 1] == b':')) {
            k += 1;
            continue;
        }
        let n = b[k..].iter().take_while(|&&c| is_ident(c)).count();
        let word = &text[k..k + n];
        if !b[k + n..].starts_with(b"::") {
            k += n;
            continue;
        }
        let mut seg = vec![word.to_string()];
        let mut j = k + n;
        while b[j..].starts_with(b"::") && b.get(j + 2).is_some_and(|&c| is_ident(c)) {
            let l = b[j + 2..].iter().take_while(|&&c| is_ident(c)).count();
            seg.push(text[j + 2..j + 2 + l].to_string());
            j += 2 + l;
        }
        if matches!(word, "crate" | "super") {
            if let Some(abs) = absolute(&seg, here, &kids) {
                m.refs.push((abs, ev(k, seg.join("::"))));
            }
        } else {
            m.externs.push((word.to_string(), ev(k, seg.join("::"))));
        }
        k = j;
    }
}

fn read_crate(root: &str) -> Crate {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("src").join(root);
    let src = std::fs::read_to_string(&file).expect("crate root");
    let t = strip_test_items(&clean(&src));
    let mut krate = Crate {
        modules: BTreeMap::new(),
    };
    let len = t.len();
    read_module(&mut krate, &file, &t, (0, len), Vec::new());
    krate
}

/// The module that defines what `path` names: its longest module prefix, through `pub use`
/// re-exports.
fn resolve(krate: &Crate, path: &ModPath) -> ModPath {
    let mut path = path.clone();
    for _ in 0..16 {
        let mut k = path.len();
        while k > 0 && !krate.modules.contains_key(&path[..k]) {
            k -= 1;
        }
        let module = path[..k].to_vec();
        let Some(name) = path.get(k) else {
            return module;
        };
        match krate.modules[&module].reexports.get(name) {
            Some(target) if target != &path[..=k] => {
                let mut next = target.clone();
                next.extend_from_slice(&path[k + 1..]);
                path = next;
            }
            _ => return module,
        }
    }
    path
}

fn show(p: &[String]) -> String {
    if p.is_empty() {
        "crate".into()
    } else {
        p.join("::")
    }
}

/// A module path with a [`COMPONENTS`] prefix joined into one top-level segment
/// (`table::codec::poses` → `"table::codec"`, `poses`).
fn lift(p: &ModPath) -> ModPath {
    for c in COMPONENTS {
        let seg: Vec<&str> = c.split("::").collect();
        if p.len() >= seg.len() && p.iter().zip(&seg).all(|(a, b)| a == b) {
            let mut out = vec![c.to_string()];
            out.extend_from_slice(&p[seg.len()..]);
            return out;
        }
    }
    p.clone()
}

/// Sibling edges: a::x::… → a::y::… becomes a::x → a::y.
fn sibling_edges(krate: &Crate) -> BTreeMap<(ModPath, ModPath), Vec<Evidence>> {
    let mut edges: BTreeMap<(ModPath, ModPath), Vec<Evidence>> = BTreeMap::new();
    for (from, m) in &krate.modules {
        let from = &lift(from);
        for (path, ev) in &m.refs {
            let to = lift(&resolve(krate, path));
            let common = from.iter().zip(&to).take_while(|(a, b)| a == b).count();
            if common == from.len() || common == to.len() {
                continue; // the same module, a parent or a child
            }
            let key = (from[..=common].to_vec(), to[..=common].to_vec());
            edges.entry(key).or_default().push(ev.clone());
        }
    }
    edges
}

/// Strongly connected sets of two or more modules (Tarjan).
fn cycles(edges: &BTreeMap<(ModPath, ModPath), Vec<Evidence>>) -> Vec<Vec<ModPath>> {
    let mut adj: BTreeMap<&ModPath, Vec<&ModPath>> = BTreeMap::new();
    for (a, b) in edges.keys() {
        adj.entry(a).or_default().push(b);
        adj.entry(b).or_default();
    }
    struct T<'a> {
        adj: BTreeMap<&'a ModPath, Vec<&'a ModPath>>,
        index: BTreeMap<&'a ModPath, usize>,
        low: BTreeMap<&'a ModPath, usize>,
        stack: Vec<&'a ModPath>,
        on: BTreeSet<&'a ModPath>,
        out: Vec<Vec<ModPath>>,
    }
    fn visit<'a>(t: &mut T<'a>, v: &'a ModPath) {
        let n = t.index.len();
        t.index.insert(v, n);
        t.low.insert(v, n);
        t.stack.push(v);
        t.on.insert(v);
        for w in t.adj[v].clone() {
            if !t.index.contains_key(w) {
                visit(t, w);
                let l = t.low[w].min(t.low[v]);
                t.low.insert(v, l);
            } else if t.on.contains(w) {
                let l = t.index[w].min(t.low[v]);
                t.low.insert(v, l);
            }
        }
        if t.low[v] == t.index[v] {
            let mut set = Vec::new();
            while let Some(w) = t.stack.pop() {
                t.on.remove(w);
                set.push(w.clone());
                if w == v {
                    break;
                }
            }
            if set.len() > 1 {
                set.sort();
                t.out.push(set);
            }
        }
    }
    let nodes: Vec<&ModPath> = adj.keys().copied().collect();
    let mut t = T {
        adj,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        out: Vec::new(),
    };
    for v in nodes {
        if !t.index.contains_key(v) {
            visit(&mut t, v);
        }
    }
    t.out
}

fn layer_of(layers: &[(&str, &[&str])], module: &str) -> Option<usize> {
    layers.iter().position(|(_, ms)| ms.contains(&module))
}

/// Every problem of one crate, one line each.
fn problems(root: &str, layers: &[(&str, &[&str])]) -> Vec<String> {
    let krate = read_crate(root);
    let edges = sibling_edges(&krate);
    let mut out = Vec::new();
    let found = cycles(&edges);
    // The allowed cycles are the library's: one that is gone must leave the list.
    for allowed in ALLOWED_CYCLES.iter().filter(|_| root == "lib.rs") {
        let mut want: Vec<String> = allowed.iter().map(|s| s.to_string()).collect();
        want.sort();
        if !found
            .iter()
            .any(|set| set.iter().map(|p| show(p)).collect::<Vec<_>>() == want)
        {
            out.push(format!(
                "{root}: allowed cycle {{{}}} is gone: remove it from ALLOWED_CYCLES",
                want.join(", ")
            ));
        }
    }
    for set in found {
        let names: Vec<String> = set.iter().map(|p| show(p)).collect();
        let mut sorted = names.clone();
        sorted.sort();
        if ALLOWED_CYCLES.iter().any(|a| {
            let mut a: Vec<String> = a.iter().map(|s| s.to_string()).collect();
            a.sort();
            a == sorted
        }) {
            continue;
        }
        let mut why = Vec::new();
        for ((a, b), evs) in &edges {
            if set.contains(a) && set.contains(b) {
                let e = &evs[0];
                why.push(format!(
                    "{} -> {} ({}:{} `{}`)",
                    show(a),
                    show(b),
                    e.file,
                    e.line,
                    e.path
                ));
            }
        }
        out.push(format!(
            "{root}: import cycle {{{}}}: {}",
            names.join(", "),
            why.join("; ")
        ));
    }
    for top in krate.modules.keys().map(lift).filter(|p| p.len() == 1) {
        if layer_of(layers, &top[0]).is_none() {
            out.push(format!(
                "{root}: module `{}` is in no layer: add it to the layer list of tests/layering.rs",
                top[0]
            ));
        }
    }
    for ((a, b), evs) in &edges {
        if a.len() != 1 {
            continue;
        }
        let (Some(la), Some(lb)) = (layer_of(layers, &a[0]), layer_of(layers, &b[0])) else {
            continue;
        };
        if lb > la {
            for e in evs {
                out.push(format!(
                    "{root}: {} (layer {}) imports {} (layer {}, above it): {}:{} `{}`",
                    a[0], layers[la].0, b[0], layers[lb].0, e.file, e.line, e.path
                ));
            }
        }
    }
    // clap only where the arguments are declared (and parsed).
    for m in krate.modules.values() {
        let f = rel(&m.file);
        if f == "src/cli.rs" || f == "src/main.rs" {
            continue;
        }
        for (name, e) in &m.externs {
            if name == "clap" {
                out.push(format!(
                    "{root}: clap outside src/cli.rs: {}:{} `{}`",
                    e.file, e.line, e.path
                ));
            }
        }
    }
    out
}

#[test]
fn no_import_cycles_and_no_import_against_the_layers() {
    let mut all = problems("lib.rs", LIB_LAYERS);
    all.extend(problems("main.rs", BIN_LAYERS));
    assert!(
        all.is_empty(),
        "{} layering problem(s):\n{}",
        all.len(),
        all.join("\n")
    );
}

#[test]
fn the_reader_sees_the_modules_and_their_imports() {
    let krate = read_crate("lib.rs");
    let p = |s: &str| s.split("::").map(String::from).collect::<ModPath>();
    // File modules, a directory module and an inline module are all found.
    for m in ["table", "table::codec", "catalog", "measurement::solve"] {
        assert!(krate.modules.contains_key(&p(m)), "module {m} not read");
    }
    // Test modules are left out.
    assert!(
        !krate
            .modules
            .keys()
            .any(|k| k.last().is_some_and(|l| l == "tests"))
    );
    // `pub use` re-exports are followed: the library root re-exports nothing, but the
    // table facade re-exports the guard's reader.
    assert_eq!(resolve(&krate, &p("table::read_user_table")), p("table::guard"));
    // Edges exist (the reader did not come back empty).
    assert!(sibling_edges(&krate).len() > 50);
}

#[test]
fn a_cycle_and_a_layer_violation_are_found() {
    let e = |line| Evidence {
        file: "x.rs".into(),
        line,
        path: "crate::y".into(),
    };
    let p = |s: &str| vec![s.to_string()];
    let mut edges = BTreeMap::new();
    edges.insert((p("a"), p("b")), vec![e(1)]);
    edges.insert((p("b"), p("c")), vec![e(2)]);
    edges.insert((p("c"), p("a")), vec![e(3)]);
    edges.insert((p("c"), p("d")), vec![e(4)]);
    assert_eq!(cycles(&edges), vec![vec![p("a"), p("b"), p("c")]]);
    let toks = use_tokens("crate::table::{self, codec::{A, B as C}, stamp::*}");
    let mut paths = Vec::new();
    parse_use_tree(&toks, &mut 0, &[], &mut paths);
    let shown: Vec<(String, Option<String>)> = paths.into_iter().map(|(s, n)| (s.join("::"), n)).collect();
    assert_eq!(
        shown,
        vec![
            ("crate::table".into(), Some("table".into())),
            ("crate::table::codec::A".into(), Some("A".into())),
            ("crate::table::codec::B".into(), Some("C".into())),
            ("crate::table::stamp".into(), None),
        ]
    );
    let layers: &[(&str, &[&str])] = &[("low", &["low"]), ("high", &["high"])];
    assert_eq!(layer_of(layers, "high"), Some(1));
}

/// Where a table's columns may be read by name: the table layer (schemas, codecs, the
/// [`Table`](poecal::table::codec::Table) types) and the input parsers (log ingest, URDF/DH).
/// Everything else decodes through a `Table` type (issue 26), so that what a table holds is
/// its schema's to say, never a guess from its column names.
const COLUMN_READERS: &[&str] = &["src/table/", "src/ingest/", "src/robot/"];

/// Table column reads by name in `code` (comments and literals already blanked): the
/// column helpers, `df.column(…)`, `.column(` of a literal (blanked to spaces), a reference
/// or another column's name. A matrix's `.column(2)` / `.column(k)` is not one.
fn column_reads(code: &str) -> Vec<usize> {
    let helpers = [
        "f64_column(",
        "i64_column(",
        "str_column(",
        "bool_column(",
        "f64_column_nan(",
    ];
    let b = code.as_bytes();
    let mut at = Vec::new();
    for (i, _) in code.match_indices(".column(") {
        let arg = code[i + ".column(".len()..].trim_start_matches(' ');
        let by_name = code[..i].ends_with("df")
            || arg.starts_with('&')
            || arg.starts_with(')')
            || arg.starts_with("c.name(");
        if by_name {
            at.push(line_of(code, i));
        }
    }
    for h in helpers {
        for (i, _) in code.match_indices(h) {
            if i == 0 || !is_ident(b[i - 1]) {
                at.push(line_of(code, i));
            }
        }
    }
    at
}

#[test]
fn no_table_column_is_read_by_name_outside_the_table_layer() {
    let mut found = Vec::new();
    let mut stack = vec![PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/src"))];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            let r = rel(&p);
            if p.extension().is_none_or(|x| x != "rs") || COLUMN_READERS.iter().any(|a| r.starts_with(a)) {
                continue;
            }
            // Test modules in their own files (`tests.rs`, `*_tests.rs`) are test code.
            let stem = p.file_stem().unwrap().to_string_lossy();
            if stem == "tests" || stem.ends_with("_tests") {
                continue;
            }
            let code = clean(&strip_test_items(&std::fs::read_to_string(&p).unwrap()));
            found.extend(column_reads(&code).into_iter().map(|l| format!("{r}:{l}")));
        }
    }
    assert!(
        found.is_empty(),
        "{} table column read(s) by name outside {COLUMN_READERS:?}; decode through a Table type (src/table/codec/columns.rs) instead:\n{}",
        found.len(),
        found.join("\n")
    );
    // The check sees what it looks for.
    let sample =
        clean("let a = df.column(\"qw\"); let b = rot.column(2); let c = t::i64_column(&df, \"x\", p);");
    assert_eq!(column_reads(&sample).len(), 2);
}
