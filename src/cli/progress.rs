//! The CLI's one [`Progress`] sink, for every command: on stderr, step
//! lines at most one every two seconds (none for work that ends sooner);
//! counted items as a bar on a terminal, a line every tenth of the way
//! otherwise; notes always; with `-q` notes only.

use crate::progress::{Event, Kind, Progress};
use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::Instant;

/// Seconds between step lines (and before the first).
const STEP_EVERY_MS: u128 = 2000;

struct State {
    start: Instant,
    last_ms: u128,
    bar: Option<indicatif::ProgressBar>,
}

/// The sink for a command run with `quiet` (`-q`).
pub(crate) fn for_cli(quiet: bool) -> Progress {
    let terminal = std::io::stderr().is_terminal();
    let state = Mutex::new(State { start: Instant::now(), last_ms: 0, bar: None });
    Progress::new(move |e| {
        let Ok(mut st) = state.lock() else { return };
        match e.kind {
            Kind::Note => match &st.bar {
                Some(b) => b.println(e.what),
                None => eprintln!("{}", e.what),
            },
            _ if quiet => {}
            Kind::Step => step(&mut st, e),
            Kind::Status => {
                if !terminal {
                    eprintln!("{}", e.what);
                }
            }
            Kind::Item { unit } => {
                let total = e.total.unwrap_or(0);
                if terminal {
                    bar(&mut st, e, None, &format!("{} {unit}", e.what));
                } else if e.done.is_multiple_of((total / 10).max(1)) || e.done == total {
                    tracing::info!(done = e.done, total, "{} progress", e.what);
                    eprintln!("{}: {}/{total} {unit}", e.what, e.done);
                }
            }
            Kind::Bar { unit } => {
                if terminal {
                    let template =
                        format!("{{bar:40}} {{pos}}/{{len}} {unit}, {{msg}} [{{elapsed}} / ETA {{eta}}]");
                    bar(&mut st, e, Some(&template), e.what);
                }
            }
        }
    })
}

/// A step line, throttled.
fn step(st: &mut State, e: &Event<'_>) {
    let now = st.start.elapsed().as_millis();
    if now < STEP_EVERY_MS || now - st.last_ms < STEP_EVERY_MS {
        return;
    }
    st.last_ms = now;
    match e.total {
        Some(t) => eprintln!("{} {} of at most {t}", e.what, e.done),
        None => eprintln!("{}: {} so far", e.what, e.done),
    }
}

/// The bar at `e.done` of `e.total` (made on the first report, cleared at
/// the last).
fn bar(st: &mut State, e: &Event<'_>, template: Option<&str>, message: &str) {
    let total = e.total.unwrap_or(0) as u64;
    let b = st.bar.get_or_insert_with(|| {
        let b = indicatif::ProgressBar::new(total);
        if let Some(t) = template {
            b.set_style(
                indicatif::ProgressStyle::with_template(t)
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
        }
        b
    });
    b.set_message(message.to_string());
    b.set_position(e.done as u64);
    if e.done as u64 >= total {
        b.finish_and_clear();
        st.bar = None;
    }
}
