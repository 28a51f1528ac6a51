//! The `etde` command-line tool.

fn main() {
    let cli = etde::cli::Cli::parse();
    // `-q`: errors only (warnings stay in the output file where a command
    // stores them); ETDE_LOG, when set, decides.
    let default = if cli.quiet { "error" } else { "warn" };
    let filter = tracing_subscriber::EnvFilter::try_from_env("ETDE_LOG").unwrap_or_else(|_| default.into());
    use std::io::IsTerminal;
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .init();
    match etde::cli::run(cli) {
        Ok(0) => {}
        Ok(code) => std::process::exit(code),
        Err(e) => {
            let code = etde::cli::exit_code(&e);
            let class = if code == 2 { "bad input" } else { "failed" };
            eprintln!("error ({class}, exit {code}): {e}");
            std::process::exit(code);
        }
    }
}
