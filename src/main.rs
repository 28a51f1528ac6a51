//! The `etde` command-line tool.

fn main() {
    let cli = etde::cli::Cli::parse();
    // `-q`: errors only (warnings stay in the output file where a command
    // stores them); ETDE_LOG, when set, decides. Each warning once.
    etde::cli::init_logging(cli.quiet);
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
