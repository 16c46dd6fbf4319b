//! The `skylane` binary: parse the command line, set up logging, run, report one error line.

use std::io::IsTerminal;

use clap::Parser;

fn main() {
    // clap's whole message: the argument, what is wrong, the usage line (exit 2).
    let cli = skylane::cli::Cli::parse();
    // The daemon says what it does (a systemd journal's lines); the other commands print their
    // own results and log only warnings. RUST_LOG overrides both.
    let default = match cli.command {
        skylane::cli::Command::Run(_) => "warn,skylane=info",
        _ => "warn",
    };
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default)),
        )
        .with_ansi(std::io::stderr().is_terminal())
        .with_writer(std::io::stderr)
        .init();
    if let Err(e) = skylane::cli::run(cli) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
