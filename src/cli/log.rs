//! Logging on the command line: `tracing` to stderr (`-q`: errors only;
//! `ETDE_LOG` decides when set), each warning printed once per process.
//!
//! A command may run the engine several times on one job (thresholds and
//! the predictions of both network models beside a simulation; every
//! point of a design), so one condition would warn once per run; the
//! [`OncePerProcess`] layer drops a warning or error whose target and
//! fields were already printed.

use std::collections::HashSet;
use std::fmt::Write as _;
use std::sync::Mutex;
use tracing::{Event, Level, Subscriber};
use tracing_subscriber::layer::{Context, Layer, SubscriberExt};
use tracing_subscriber::util::SubscriberInitExt;

/// Install the process's subscriber (once, from `main`).
pub(crate) fn init_logging(quiet: bool) {
    use std::io::IsTerminal;
    let default = if quiet { "error" } else { "warn" };
    let filter = tracing_subscriber::EnvFilter::try_from_env("ETDE_LOG").unwrap_or_else(|_| default.into());
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .finish()
        .with(OncePerProcess::default())
        .try_init()
        .ok(); // a second call in one process (Python's `etde.cli`) keeps the first
}

/// Drops a warning (or error) identical to one already printed: same
/// target, same message and fields. Other levels pass.
#[derive(Debug, Default)]
pub struct OncePerProcess {
    seen: Mutex<HashSet<String>>,
}

impl OncePerProcess {
    /// Whether `event` is printed: always below WARN, once for WARN and ERROR.
    fn first(&self, event: &Event<'_>) -> bool {
        let meta = event.metadata();
        if *meta.level() > Level::WARN {
            return true;
        }
        let mut key = format!("{} {}:", meta.level(), meta.target());
        event.record(&mut Fields(&mut key));
        self.seen.lock().map_or(true, |mut seen| seen.insert(key))
    }
}

impl<S: Subscriber> Layer<S> for OncePerProcess {
    fn event_enabled(&self, event: &Event<'_>, _ctx: Context<'_, S>) -> bool {
        self.first(event)
    }
}

/// An event's fields as text (`name=value;`).
struct Fields<'a>(&'a mut String);

impl tracing::field::Visit for Fields<'_> {
    fn record_debug(&mut self, field: &tracing::field::Field, value: &dyn std::fmt::Debug) {
        let _ = write!(self.0, " {}={value:?};", field.name());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;
    use tracing_subscriber::layer::SubscriberExt;

    /// Counts the events that reach it.
    struct Count(Arc<Mutex<usize>>);

    impl<S: Subscriber> Layer<S> for Count {
        fn on_event(&self, _e: &Event<'_>, _c: Context<'_, S>) {
            if let Ok(mut n) = self.0.lock() {
                *n += 1;
            }
        }
    }

    #[test]
    fn a_repeated_warning_is_printed_once_and_other_levels_always() {
        let n = Arc::new(Mutex::new(0));
        let sub = tracing_subscriber::registry().with(OncePerProcess::default()).with(Count(n.clone()));
        tracing::subscriber::with_default(sub, || {
            for _ in 0..3 {
                tracing::warn!(steps = 8, "thresholds were clipped");
            }
            tracing::warn!(steps = 9, "thresholds were clipped");
            tracing::error!("bad");
            tracing::error!("bad");
            for _ in 0..3 {
                tracing::info!("progress");
            }
        });
        // 1 + 1 warnings (different fields), 1 error, 3 infos.
        assert_eq!(*n.lock().unwrap(), 6);
    }
}
