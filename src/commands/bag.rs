//! `poecal bag info BAG`: what a ROS 2 bag holds — its files, and per topic the message
//! type, the schema and message encodings and the count — read the way ingest reads it
//! (the data section streamed from the start, so a bag without a summary or cut short is
//! listed as far as it is valid, with the damage).

use crate::cli::{BagArgs, BagCommand};
use anyhow::{Result, anyhow};
use poecal::ingest::bag::{files, read};

pub fn run(a: BagArgs) -> Result<()> {
    match a.what {
        BagCommand::Info { bag } => info(&bag),
    }
}

fn info(bag: &std::path::Path) -> Result<()> {
    let b = files::resolve(bag).map_err(|m| anyhow!("{}: {m}", bag.display()))?;
    println!("bag {}: {} file(s)", bag.display(), b.files.len());
    for f in &b.files {
        let size = std::fs::metadata(f).map(|m| m.len()).unwrap_or(0);
        println!("  {}  {size} bytes", f.display());
    }
    let mut s = read::BagStream::new(b.files.clone());
    let (mut first, mut last) = (u64::MAX, 0u64);
    while s
        .next(|run| {
            run.each(|m| {
                first = first.min(m.log_time_ns);
                last = last.max(m.log_time_ns);
            });
            Some(())
        })
        .map_err(|(f, m)| anyhow!("{}: {m}", f.display()))?
        .is_some()
    {}
    if s.messages() == 0 {
        println!("  no messages (an empty bag)");
    } else {
        println!(
            "  {} messages, log time {:.3} s (from {} ns to {} ns)",
            s.messages(),
            (last - first) as f64 * 1e-9,
            first,
            last
        );
    }
    println!("topics (type [schema encoding/message encoding] count):");
    for l in read::topic_lines(s.counts()) {
        println!("  {l}");
    }
    for d in &s.damage {
        println!(
            "damaged: {}: {} (after {} messages of the bag; the rest of that file is not read)",
            d.file.display(),
            d.error,
            d.messages_before
        );
    }
    for (topic, n) in &b.counts {
        let read = s.counts().get(topic).map(|c| c.1).unwrap_or(0);
        if read != *n {
            println!("metadata.yaml counts {n} messages on {topic}; {read} were read");
        }
    }
    Ok(())
}
