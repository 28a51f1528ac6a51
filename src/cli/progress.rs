//! Progress of a command's counted loop on the command line: a bar on a
//! terminal, a line every tenth otherwise, nothing with `-q`.

use crate::commands::Count;
use std::io::IsTerminal;
use std::sync::OnceLock;

/// One run's progress display, made on the first tick.
pub(super) struct CountBar {
    quiet: bool,
    bar: OnceLock<Option<indicatif::ProgressBar>>,
}

impl CountBar {
    /// A display (silent with `quiet`).
    pub(super) fn new(quiet: bool) -> Self {
        CountBar { quiet, bar: OnceLock::new() }
    }

    /// `done` of `c.total` are done.
    pub(super) fn tick(&self, c: &Count, done: usize) {
        if self.quiet {
            return;
        }
        let bar = self.bar.get_or_init(|| {
            std::io::stderr().is_terminal().then(|| {
                let b = indicatif::ProgressBar::new(c.total as u64);
                b.set_message(format!("{} {}", c.command, c.unit));
                b
            })
        });
        if let Some(b) = bar {
            b.set_position(done as u64);
            return;
        }
        let step = (c.total / 10).max(1);
        if done.is_multiple_of(step) || done == c.total {
            tracing::info!(command = c.command, done, total = c.total, "progress");
            eprintln!("{}: {done}/{} {}", c.command, c.total, c.unit);
        }
    }

    /// Clear the bar (if one was drawn).
    pub(super) fn finish(&self) {
        if let Some(Some(b)) = self.bar.get() {
            b.finish_and_clear();
        }
    }
}
