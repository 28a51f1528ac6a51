//! The `etde` command-line tool.

fn main() {
    let code = etde::cli::main_from(std::env::args_os());
    if code != 0 {
        std::process::exit(code);
    }
}
