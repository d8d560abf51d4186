//! `poecal stages`, `poecal tables DIR`, `poecal schema [TABLE]`.

use anyhow::{Context, Result};
use poecal::catalog::RunFolder;
use poecal::stages::{Arity, External, KINDS};
use poecal::{schema, table};
use std::path::Path;

/// Every stage kind with its ports and parameters (from their declarations).
pub fn stages() -> Result<()> {
    for k in KINDS {
        println!("{:<12} {}", k.name(), k.summary());
        let port = |p: &poecal::stages::Port| {
            let arity = match p.arity {
                Arity::One => "",
                Arity::Optional => ", optional",
                Arity::Many => ", one or more",
            };
            // A family port lists its members: poses or points on one port.
            let schemas = match p.family {
                Some(f) => format!("{}: {}", f.name, f.schemas.join(" | ")),
                None => p.schema.to_string(),
            };
            format!("{} ({schemas}{arity})", p.role)
        };
        let mut uses: Vec<String> = k.inputs().iter().map(port).collect();
        uses.extend(k.external().iter().map(|e| match e {
            External::SessionLogs => "the session's logs (session.toml)".to_string(),
        }));
        println!(
            "  uses:   {}",
            if uses.is_empty() {
                "-".into()
            } else {
                uses.join(", ")
            }
        );
        let writes: Vec<String> = k.outputs().iter().map(port).collect();
        println!("  writes: {}", writes.join(", "));
        for d in k.param_docs() {
            println!("  param {} ({}) = {}: {}", d.name, d.type_name, d.default, d.help);
        }
        println!();
    }
    Ok(())
}

/// What a run wrote: every table with rows, columns and metadata.
pub fn tables(dir: &Path) -> Result<()> {
    let folder = RunFolder::at(dir);
    let names = folder.table_names();
    if names.is_empty() && !dir.is_dir() {
        anyhow::bail!("{}: no such folder", dir.display());
    }
    for name in names {
        let p = folder.table_path(&name);
        let f = std::fs::File::open(&p).with_context(|| format!("opening {}", p.display()))?;
        let mut reader = <polars::prelude::ParquetReader<_> as polars::prelude::SerReader<_>>::new(f);
        let md = reader
            .get_metadata()
            .ok()
            .and_then(|m| m.key_value_metadata().clone());
        let df = table::read_user_table(&p)?;
        println!("{name}: {} rows × {} columns", df.height(), df.width());
        let cols: Vec<String> = df
            .columns()
            .iter()
            .map(|c| format!("{} {}", c.name(), c.dtype()))
            .collect();
        println!("  columns: {}", cols.join(", "));
        for e in md
            .iter()
            .flatten()
            .filter(|e| e.key.starts_with("poecal.") && e.key != "poecal.units")
        {
            println!("  {} = {}", e.key, e.value.clone().unwrap_or_default());
        }
    }
    Ok(())
}

/// The schema of one table, or of all.
pub fn schema(table: Option<&str>) -> Result<()> {
    match table {
        Some(t) => print!("{}", schema::get(t)?.describe()),
        None => {
            for t in schema::table_names() {
                println!("{}", schema::get(t)?.describe());
            }
        }
    }
    Ok(())
}
