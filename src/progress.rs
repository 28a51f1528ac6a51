//! Progress passed like [`crate::par::Par`]: a [`Progress`] value that the
//! engines, runs and batches report to, and that prints nothing itself. The
//! CLI builds the one that prints (`src/cli/progress.rs`); a library user
//! passes [`Progress::off`] or its own sink. A progress value may also
//! carry a stop flag ([`Progress::with_stop`]): the long loops (delays,
//! replications, region rows) look at it and end the run with
//! [`EtdeError::Interrupted`] soon after it is set (the Python package sets
//! it on Ctrl-C).

use crate::error::EtdeError;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// What a report is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind<'a> {
    /// A step of long work (delays, calibration rounds): `done` of at most
    /// `total`.
    Step,
    /// One of `total` like items (`unit`: "rows", "replications"): a bar,
    /// or a count every tenth of the way.
    Item {
        /// What the items are.
        unit: &'a str,
    },
    /// One of `total` items for a bar only (`what`: the bar's message);
    /// where no bar shows, the caller's [`Kind::Status`] lines say how far.
    Bar {
        /// What the items are.
        unit: &'a str,
    },
    /// A status line (`what`, verbatim) for where no bar shows.
    Status,
    /// A line for the user (`what`, verbatim), whatever else shows, also
    /// when quiet.
    Note,
}

/// One report.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Event<'a> {
    /// What is being done (the line itself for [`Kind::Note`]).
    pub what: &'a str,
    /// Done so far.
    pub done: usize,
    /// The whole (`None`: open-ended).
    pub total: Option<usize>,
    /// What the report is about.
    pub kind: Kind<'a>,
}

type Sink = dyn Fn(&Event<'_>) + Send + Sync;

/// Where progress goes: nowhere ([`Progress::off`], the default) or to a
/// sink. Cheap to clone and shared across threads.
#[derive(Clone, Default)]
pub struct Progress {
    sink: Option<Arc<Sink>>,
    stop: Option<Arc<AtomicBool>>,
}

impl std::fmt::Debug for Progress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.sink.is_some() { "Progress(on)" } else { "Progress(off)" })
    }
}

impl Progress {
    /// No progress.
    pub fn off() -> Self {
        Self { sink: None, stop: None }
    }

    /// Progress to `sink`.
    pub fn new(sink: impl Fn(&Event<'_>) + Send + Sync + 'static) -> Self {
        Self { sink: Some(Arc::new(sink)), stop: None }
    }

    /// The same progress, with a stop flag: once `flag` is set, the run
    /// ends with [`EtdeError::Interrupted`] at its next check.
    pub fn with_stop(mut self, flag: Arc<AtomicBool>) -> Self {
        self.stop = Some(flag);
        self
    }

    /// Whether the stop flag is set.
    pub fn stopped(&self) -> bool {
        self.stop.as_ref().is_some_and(|f| f.load(Ordering::Relaxed))
    }

    /// `Err(Interrupted)` once the stop flag is set.
    pub fn check(&self) -> Result<(), EtdeError> {
        if self.stopped() {
            Err(EtdeError::Interrupted)
        } else {
            Ok(())
        }
    }

    /// The stop flag, if any (for loops that look at it directly).
    pub fn stop_flag(&self) -> Option<&AtomicBool> {
        self.stop.as_deref()
    }

    /// Whether anything listens.
    #[cfg(test)]
    pub(crate) fn is_on(&self) -> bool {
        self.sink.is_some()
    }

    fn send(&self, event: &Event<'_>) {
        if let Some(s) = &self.sink {
            s(event);
        }
    }

    /// `done` of `total` (`None`: open-ended) steps of `what`.
    pub fn report(&self, what: &str, done: usize, total: Option<usize>) {
        self.send(&Event { what, done, total, kind: Kind::Step });
    }

    /// [`Self::report`], then [`Self::check`]: the step of a long loop that
    /// also ends the run when it is asked to stop.
    pub(crate) fn report_or_stop(
        &self,
        what: &str,
        done: usize,
        total: Option<usize>,
    ) -> Result<(), EtdeError> {
        self.report(what, done, total);
        self.check()
    }

    /// `done` of `total` items (`unit`) of `what`.
    pub fn item(&self, what: &str, unit: &str, done: usize, total: usize) {
        self.send(&Event { what, done, total: Some(total), kind: Kind::Item { unit } });
    }

    /// `done` of `total` items (`unit`) for a bar whose message is `what`.
    pub fn bar(&self, what: &str, unit: &str, done: usize, total: usize) {
        self.send(&Event { what, done, total: Some(total), kind: Kind::Bar { unit } });
    }

    /// A status line for where no bar shows.
    pub fn status(&self, line: &str) {
        self.send(&Event { what: line, done: 0, total: None, kind: Kind::Status });
    }

    /// The same sink without the [`Kind::Item`] reports (a nested run's
    /// items are not the caller's).
    pub(crate) fn without_items(&self) -> Self {
        let without = match &self.sink {
            None => Self::off(),
            Some(s) => {
                let s = Arc::clone(s);
                Self::new(move |e| {
                    if !matches!(e.kind, Kind::Item { .. }) {
                        s(e);
                    }
                })
            }
        };
        Self { stop: self.stop.clone(), ..without }
    }

    /// A line for the user.
    pub fn note(&self, line: &str) {
        self.send(&Event { what: line, done: 0, total: None, kind: Kind::Note });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    #[test]
    fn reports_reach_the_sink_and_without_items_drops_only_items() {
        let seen = Arc::new(Mutex::new(Vec::new()));
        let s = Arc::clone(&seen);
        let p = Progress::new(move |e| {
            if let Ok(mut v) = s.lock() {
                v.push(format!("{:?} {} {}", e.kind, e.what, e.done));
            }
        });
        p.report("delay", 3, Some(9));
        p.item("region", "rows", 2, 10);
        let q = p.without_items();
        q.item("simulate", "replications", 1, 4);
        q.note("a line");
        Progress::off().note("nobody hears this");
        let got = seen.lock().map(|v| v.clone()).unwrap_or_default();
        assert_eq!(got, ["Step delay 3", "Item { unit: \"rows\" } region 2", "Note a line 0"]);
        assert!(p.is_on() && !Progress::off().is_on());
    }
}
