//! `poecal` command-line interface: a thin layer over the library. Raw arguments are parsed
//! by clap ([`cli`]) and turned into library calls in [`commands`]; errors are reported
//! once, here, with the causes their message does not already quote.

mod bundled;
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
    // A file-size limit (`ulimit -f`) must fail the write that exceeds it with an error
    // naming the file (EFBIG), not kill the process with SIGXFSZ half-way through a table.
    // SAFETY: setting a signal to SIG_IGN at start-up, before any other thread exists.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
    quiet_on_closed_stdout();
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

/// `poecal … | head`: when the reader of stdout goes away, `println!` panics ("failed
/// printing to stdout: Broken pipe"); end quietly instead, as a tool killed by SIGPIPE
/// would (status 141). SIGPIPE itself stays ignored, so that a broken socket to a Rerun
/// viewer is an error and not a kill. Every other panic is reported as usual.
fn quiet_on_closed_stdout() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let msg = info
            .payload()
            .downcast_ref::<String>()
            .map(|s| s.as_str())
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if msg.starts_with("failed printing to stdout") && msg.contains("Broken pipe") {
            std::process::exit(141);
        }
        // A polars reader failing on a damaged file: the error that names the file says it
        // (poecal::table::guard catches the panic).
        if info.location().is_some_and(|l| l.file().contains("/polars-")) {
            return;
        }
        default(info)
    }));
}
