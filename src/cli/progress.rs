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
    /// The step run being timed: its text, the count and time (ms) it was
    /// first seen at, and the highest count (a count that falls below half
    /// of it starts a new run: the next evolution of a root-find).
    run: Option<(String, usize, u128, usize)>,
}

/// The sink for a command run with `quiet` (`-q`).
pub(crate) fn for_cli(quiet: bool) -> Progress {
    let terminal = std::io::stderr().is_terminal();
    let state = Mutex::new(State { start: Instant::now(), last_ms: 0, bar: None, run: None });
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

/// A step line, throttled, with the time the rest of this run takes at
/// its pace so far (an upper bound's: the run may stop sooner).
fn step(st: &mut State, e: &Event<'_>) {
    let now = st.start.elapsed().as_millis();
    // Runs side by side (a base and a refined evolution) report counts a
    // few steps apart: only a count below half the highest starts anew.
    let same_run = st.run.as_ref().is_some_and(|(w, _, _, top)| w == e.what && 2 * e.done >= *top);
    if same_run {
        if let Some(r) = st.run.as_mut() {
            r.3 = r.3.max(e.done);
        }
    } else {
        st.run = Some((e.what.to_string(), e.done, now, e.done));
    }
    if now < STEP_EVERY_MS || now - st.last_ms < STEP_EVERY_MS {
        return;
    }
    st.last_ms = now;
    match e.total {
        Some(t) => {
            let left =
                st.run.as_ref().and_then(|(_, first, t0, _)| remaining_text(*first, *t0, e.done, t, now));
            eprintln!("{} {} of at most {t}{}", e.what, e.done, left.unwrap_or_default())
        }
        None => eprintln!("{}: {} so far", e.what, e.done),
    }
}

/// `" (at most about 3 min more at this pace)"`, from a run seen at
/// `first` at `t0` ms and at `done` of `total` now (ms); `None` before a
/// second's worth of pace.
fn remaining_text(first: usize, t0: u128, done: usize, total: usize, now: u128) -> Option<String> {
    let (steps, ms) = (done.checked_sub(first)?, now.checked_sub(t0)?);
    if steps == 0 || ms < 1000 || done >= total {
        return None;
    }
    let left_s = (total - done) as f64 * ms as f64 / steps as f64 / 1000.0;
    let text = if left_s < 1.0 {
        return None;
    } else if left_s < 90.0 {
        format!("{left_s:.0} s")
    } else if left_s < 5400.0 {
        format!("{:.0} min", left_s / 60.0)
    } else {
        format!("{:.1} h", left_s / 3600.0)
    };
    Some(format!(" (at most about {text} more at this pace)"))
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

#[cfg(test)]
mod tests {
    use super::remaining_text;

    #[test]
    fn the_remaining_time_follows_the_pace() {
        // 10 steps in 2 s: 90 more take 18 s.
        assert_eq!(
            remaining_text(0, 0, 10, 100, 2000).as_deref(),
            Some(" (at most about 18 s more at this pace)")
        );
        assert_eq!(
            remaining_text(5, 1000, 15, 1000, 3000).as_deref(),
            Some(" (at most about 3 min more at this pace)")
        );
        assert_eq!(
            remaining_text(0, 0, 1, 100_000, 1000).as_deref(),
            Some(" (at most about 27.8 h more at this pace)")
        );
        assert_eq!(remaining_text(0, 0, 10, 100, 500), None, "under a second of pace");
        assert_eq!(remaining_text(10, 0, 10, 100, 5000), None, "no step yet");
    }
}
