//! `poecal` command-line interface: a thin layer over the library. Raw arguments are parsed
//! by clap ([`cli`]) and turned into library calls in [`commands`]; errors are reported
//! once, here, with the causes their message does not already quote.

mod cli;
mod commands;

use clap::Parser;

fn main() -> std::process::ExitCode {
    // `poecal … | head` ends quietly when the reader goes away, as other Unix tools do.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let args = cli::Cli::parse();
    // A fleet run reports one line per session; stage logs would drown them.
    let fleet = matches!(&args.command, cli::Command::Run(r) if r.sessions.is_some());
    let level = if args.quiet || fleet {
        tracing::Level::WARN
    } else {
        tracing::Level::INFO
    };
    tracing_subscriber::fmt()
        .with_max_level(level)
        .with_writer(std::io::stderr)
        .with_target(false)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .without_time()
        .init();
    let report = args.report_peak_memory;
    let result = commands::run(args);
    if report && let Some(kb) = commands::peak_rss_kb() {
        eprintln!("peak_rss_kb={kb}");
    }
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // Each cause once: many messages already quote their source.
            let mut shown = e.to_string();
            eprintln!("error: {shown}");
            for cause in e.chain().skip(1) {
                let c = cause.to_string();
                if !shown.contains(&c) {
                    eprintln!("  caused by: {c}");
                    shown.push_str(&c);
                }
            }
            std::process::ExitCode::from(2)
        }
    }
}
