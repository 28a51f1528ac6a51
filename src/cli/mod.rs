//! Command-line interface (`etde <command> [job.toml] [-o out.h5]`).

use crate::commands::{self, Registered};
use crate::error::EtdeError;
use clap::{CommandFactory, FromArgMatches, Parser};

pub use args::{BatchArgs, BatchPointArgs, CompletionsArgs, JobArgs, MergeArgs, Other};
pub(crate) use log::init_logging;
pub use log::OncePerProcess;

mod args;
mod batch;
mod job;
mod log;
pub(crate) mod progress;

/// `etde --version`: the crate's version and the commit it was built from
/// (`unknown` outside a git checkout).
pub(crate) const VERSION: &str =
    concat!(env!("CARGO_PKG_VERSION"), " (commit ", env!("ETDE_GIT_COMMIT"), ")");

/// etde: event-triggered density evolution over shared CSMA networks.
#[derive(Debug, Parser)]
#[command(name = "etde", version = VERSION, about, long_about = None)]
struct Parsed {
    /// Print only errors (no table, no notes).
    #[arg(short, long, global = true)]
    quiet: bool,
    /// The command.
    #[command(subcommand)]
    command: Other,
}

/// A parsed command line: `-q` and the command.
#[derive(Debug)]
pub struct Cli {
    /// Print only errors (no table, no notes).
    pub quiet: bool,
    /// The command.
    pub command: Command,
}

/// A command line's command: one of the registry's job commands
/// ([`crate::commands::REGISTRY`]), or batch, merge.
#[derive(Debug)]
pub enum Command {
    /// A job command (`evolve`, `thresholds`, …) with its arguments.
    Job(&'static dyn Registered, JobArgs),
    /// `batch`, `merge` (and the internal `batch-point`).
    Other(Other),
}

impl std::fmt::Debug for dyn Registered {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.spec().name)
    }
}

impl Cli {
    /// Parse the process's arguments (exits with clap's message on a bad
    /// command line, as `clap::Parser::parse`).
    pub fn parse() -> Self {
        Self::try_parse_from(std::env::args_os()).unwrap_or_else(|e| e.exit())
    }

    /// Parse `args` (the first is the program name).
    pub(crate) fn try_parse_from<I, T>(args: I) -> Result<Self, clap::Error>
    where
        I: IntoIterator<Item = T>,
        T: Into<std::ffi::OsString> + Clone,
    {
        let matches = command().try_get_matches_from(args)?;
        if let Some((name, sub)) = matches.subcommand() {
            if let Some(c) = commands::find(name) {
                return Ok(Cli {
                    quiet: matches.get_flag("quiet"),
                    command: Command::Job(c, job::args(c.spec(), sub)),
                });
            }
        }
        let p = Parsed::from_arg_matches(&matches)?;
        Ok(Cli { quiet: p.quiet, command: Command::Other(p.command) })
    }
}

/// The whole command line's clap definition: the job commands from the
/// registry, then batch, merge and the tools (what completions and the man
/// page are generated from).
pub fn command() -> clap::Command {
    let mut cmd = Parsed::command();
    for (i, c) in commands::REGISTRY.iter().enumerate() {
        cmd = cmd.subcommand(job::subcommand(c.spec(), i));
    }
    cmd
}

/// The whole command line from `args` (the first is the program name):
/// parse, set up logging, run, print an error as `error (<class>, exit
/// <code>): …`; returns the exit code (clap's usage errors and `--help`
/// print as clap prints them). The `etde` binary and Python's `python -m
/// etde` both run this.
pub fn main_from<I, T>(args: I) -> i32
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return e.exit_code();
        }
    };
    // `-q`: errors only (warnings stay in the output file where a command
    // stores them); ETDE_LOG, when set, decides. Each warning once.
    init_logging(cli.quiet);
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            let code = exit_code(&e);
            let class = match (code, &e) {
                (2, _) => "bad input",
                (_, EtdeError::Internal(_)) => "bug",
                _ => "failed",
            };
            eprintln!("error ({class}, exit {code}): {e}");
            code
        }
    }
}

/// Exit status for an error: 2 for bad input, 1 for anything else.
pub(crate) fn exit_code(e: &EtdeError) -> i32 {
    match e {
        EtdeError::ReadJob { .. }
        | EtdeError::Parse(_)
        | EtdeError::Invalid { .. }
        | EtdeError::Missing { .. }
        | EtdeError::Unsupported(_) => 2,
        _ => 1,
    }
}

/// Run the CLI; returns the process exit code (0, or a batch's
/// `crate::batch::EXIT_SOME_FAILED` / `crate::batch::EXIT_STOPPED`).
pub fn run(cli: Cli) -> Result<i32, EtdeError> {
    // A batch handles its own signals (stop cleanly, keep what is done).
    if !matches!(cli.command, Command::Other(Other::Batch(_))) {
        crate::output::install_signal_cleanup(progress::for_cli(cli.quiet));
    }
    match cli.command {
        Command::Job(c, args) => job::run(c, &args, cli.quiet).map(|_| 0),
        Command::Other(Other::Batch(args)) => batch::batch_cli(&args, cli.quiet),
        Command::Other(Other::Merge(args)) => batch::merge_cli(&args, cli.quiet).map(|_| 0),
        Command::Other(Other::BatchPoint(args)) => batch::batch_point_cli(&args).map(|_| 0),
        Command::Other(Other::Completions(args)) => {
            let mut out = std::io::stdout().lock();
            clap_complete::generate(args.shell, &mut command(), "etde", &mut out);
            Ok(0)
        }
        Command::Other(Other::Manpage) => {
            let mut out = std::io::stdout().lock();
            manpage(&mut out).map_err(|e| EtdeError::Output { path: "stdout".into(), msg: e.to_string() })?;
            Ok(0)
        }
    }
}

/// The man page: clap_mangen's page of `etde`, then a section per command
/// with its synopsis and options.
fn manpage(out: &mut dyn std::io::Write) -> std::io::Result<()> {
    let top = command();
    clap_mangen::Man::new(top.clone()).render(out)?;
    let mut subs: Vec<&clap::Command> = top.get_subcommands().filter(|s| !s.is_hide_set()).collect();
    subs.sort_by_key(|s| s.get_display_order());
    for sub in subs {
        writeln!(out, ".SH \"ETDE {}\"", sub.get_name().to_uppercase())?;
        let man = clap_mangen::Man::new(sub.clone().bin_name(format!("etde {}", sub.get_name())));
        man.render_description_section(out)?;
        man.render_synopsis_section(out)?;
        man.render_options_section(out)?;
    }
    Ok(())
}
