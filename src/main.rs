//! The `skylane` binary: parse the command line, set up logging, run, report one error line.

use clap::Parser;

fn main() {
    let cli = match skylane::cli::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if e.use_stderr() => {
            // One line, as every other error: clap's first line names the argument and value.
            let text = e.to_string();
            let first = text.lines().next().unwrap_or("error: invalid arguments");
            eprintln!("{first} (see --help)");
            std::process::exit(2);
        }
        Err(e) => e.exit(),
    };
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        )
        .with_writer(std::io::stderr)
        .init();
    if let Err(e) = skylane::cli::run(cli) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
