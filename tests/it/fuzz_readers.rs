//! The fuzz targets of `fuzz/` as a seeded mutation test that runs in seconds: every
//! reader poecal points at user files (`poecal::fuzzing`: joint and tracker CSV logs,
//! session, model and pipeline TOML, URDF, pose tables as CSV and Parquet) gets inputs made
//! from the seeds in `fuzz/corpus/<target>/` by random byte edits (bit flips, inserted and
//! deleted ranges, duplicated chunks, splices of other seeds, tokens such as `NaN`, `,`,
//! a byte-order mark or `[[stage]]`, truncation). Any outcome but a panic is fine; the
//! readers' own invariants (rows kept + quarantined = rows read, errors name the file)
//! panic when broken. Also checked: no input takes more than a few seconds (no hang) and the
//! process's peak memory stays bounded. A failing input is written to
//! `target/fuzz-failures/<target>-<n>` for `cargo fuzz run <target> <file>` (an input
//! that aborts the process is left in `target/fuzz-failures/<target>-last`).
//!
//! `POECAL_FUZZ_ITERATIONS` (default 300 per target) scales it.

use poecal::fuzzing;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

type Target = fn(&[u8], &Path) -> Result<String, String>;

const TOKENS: &[&[u8]] = &[
    b",",
    b"\n",
    b"\r\n",
    b"\"",
    b";",
    b"\t",
    b"NaN",
    b"nan",
    b"inf",
    b"-inf",
    b"1e308",
    b"-1e400",
    b"9223372036854775807",
    b"-0",
    b"0",
    b"\xEF\xBB\xBF",
    b"\xFF",
    b"\xC3",
    b"\0",
    b"=",
    b"[",
    b"]",
    b"[[stage]]",
    b"[[joint]]",
    b"[[frame]]",
    b"[poses]",
    b"{",
    b"}",
    b"<joint",
    b"</joint>",
    b"<link name=\"",
    b"\"/>",
    b"</robot>",
    b"<origin xyz=\"",
    b"PAR1",
    b"true",
];

fn seeds(target: &str) -> Vec<Vec<u8>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/corpus")
        .join(target);
    let mut v: Vec<(PathBuf, Vec<u8>)> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with("seed-"))
        .map(|e| (e.path(), std::fs::read(e.path()).unwrap()))
        .collect();
    v.sort();
    assert!(!v.is_empty(), "no seeds in {}", dir.display());
    v.into_iter().map(|x| x.1).collect()
}

/// One to four random edits of a seed.
fn mutate(rng: &mut ChaCha8Rng, seeds: &[Vec<u8>]) -> Vec<u8> {
    let mut b = seeds[rng.random_range(0..seeds.len())].clone();
    for _ in 0..rng.random_range(1..=4) {
        let n = b.len();
        let at = if n == 0 { 0 } else { rng.random_range(0..=n) };
        match rng.random_range(0..9) {
            0 if n > 0 => {
                let i = rng.random_range(0..n);
                b[i] ^= 1 << rng.random_range(0..8);
            }
            1 if n > 0 => {
                let i = rng.random_range(0..n);
                b[i] = rng.random();
            }
            2 => {
                let t = TOKENS[rng.random_range(0..TOKENS.len())];
                b.splice(at..at, t.iter().copied());
            }
            3 if n > 0 => {
                let len = rng.random_range(1..=(n - at.min(n - 1)).min(64));
                let from = at.min(n - 1);
                b.drain(from..(from + len).min(n));
            }
            4 if n > 0 => {
                let from = rng.random_range(0..n);
                let len = rng.random_range(1..=(n - from).min(256));
                let chunk: Vec<u8> = b[from..from + len].to_vec();
                b.splice(at..at, chunk);
            }
            5 => b.truncate(at),
            6 => {
                let other = &seeds[rng.random_range(0..seeds.len())];
                let from = rng.random_range(0..=other.len());
                b.truncate(at);
                b.extend_from_slice(&other[from..]);
            }
            7 if n > 0 => {
                // A line repeated (duplicate rows, duplicate keys).
                let start = b[..at.min(n)]
                    .iter()
                    .rposition(|&c| c == b'\n')
                    .map_or(0, |i| i + 1);
                let end = b[at.min(n)..]
                    .iter()
                    .position(|&c| c == b'\n')
                    .map_or(n, |i| at.min(n) + i + 1);
                let line: Vec<u8> = b[start..end].to_vec();
                for _ in 0..rng.random_range(1..4) {
                    b.splice(end..end, line.iter().copied());
                }
            }
            _ => {
                let t = TOKENS[rng.random_range(0..TOKENS.len())];
                let end = (at + t.len()).min(n);
                b.splice(at.min(n)..end, t.iter().copied());
            }
        }
    }
    b
}

fn peak_rss_mb() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb: f64 = s
        .lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()?;
    Some(kb / 1024.0)
}

#[test]
fn readers_survive_mutated_inputs() {
    let targets: [(&str, Target); 8] = [
        ("joint_log", fuzzing::joint_log),
        ("tracker_log", fuzzing::tracker_log),
        ("session_file", fuzzing::session_file),
        ("model_file", fuzzing::model_file),
        ("pipeline_file", fuzzing::pipeline_file),
        ("urdf", |b, _| fuzzing::urdf(b)),
        ("pose_table_csv", |b, d| fuzzing::pose_table(b, "csv", d)),
        ("pose_table_parquet", |b, d| fuzzing::pose_table(b, "parquet", d)),
    ];
    let iterations: usize = std::env::var("POECAL_FUZZ_ITERATIONS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(300);
    let scratch = std::env::temp_dir().join(format!("poecal-fuzz-suite-{}", std::process::id()));
    let failures = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/fuzz-failures");
    // Panics are the findings here: keep the default hook from printing each one.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    std::fs::create_dir_all(&failures).unwrap();
    let mut problems = Vec::new();
    let t_all = Instant::now();
    for (k, (name, target)) in targets.iter().enumerate() {
        let dir = scratch.join(name);
        std::fs::create_dir_all(&dir).unwrap();
        let seeds = seeds(name);
        let mut rng = ChaCha8Rng::seed_from_u64(18 + k as u64);
        let (mut ok, mut err, mut slowest) = (0, 0, Duration::ZERO);
        let t0 = Instant::now();
        for i in 0..iterations {
            // The seeds themselves first, then mutations.
            let input = if i < seeds.len() {
                seeds[i].clone()
            } else {
                mutate(&mut rng, &seeds)
            };
            // An abort (not a panic: e.g. an allocation failure) ends the process; the input
            // it died on is then in target/fuzz-failures/<target>-last.
            std::fs::write(failures.join(format!("{name}-last")), &input).unwrap();
            let t = Instant::now();
            let r = std::panic::catch_unwind(|| target(&input, &dir));
            slowest = slowest.max(t.elapsed());
            match r {
                Ok(Ok(_)) => ok += 1,
                Ok(Err(_)) => err += 1,
                Err(p) => {
                    let msg = p
                        .downcast_ref::<String>()
                        .cloned()
                        .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                        .unwrap_or_default();
                    std::fs::create_dir_all(&failures).unwrap();
                    let f = failures.join(format!("{name}-{i}"));
                    std::fs::write(&f, &input).unwrap();
                    problems.push(format!(
                        "{name}: input {i} panicked: {msg} (input: {})",
                        f.display()
                    ));
                }
            }
            if t.elapsed() > Duration::from_secs(5) {
                problems.push(format!(
                    "{name}: input {i} took {:.1} s",
                    t.elapsed().as_secs_f64()
                ));
            }
        }
        println!(
            "{name:<20} {iterations} inputs in {:.2} s: {ok} read, {err} rejected with an error; slowest {:.1} ms",
            t0.elapsed().as_secs_f64(),
            slowest.as_secs_f64() * 1e3
        );
    }
    std::panic::set_hook(hook);
    let peak = peak_rss_mb().unwrap_or(0.0);
    println!(
        "all targets: {:.2} s, peak RSS {peak:.0} MB",
        t_all.elapsed().as_secs_f64()
    );
    let _ = std::fs::remove_dir_all(&scratch);
    assert!(
        problems.is_empty(),
        "{} problems:\n{}",
        problems.len(),
        problems.join("\n")
    );
    assert!(peak < 2048.0, "peak memory {peak:.0} MB");
}
