//! Progress lines for long work on stderr (the CLI turns them on unless
//! `-q`; a library user sees nothing unless it calls [`enable`]). At most
//! one line every two seconds, and none for work that ends sooner.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::OnceLock;
use std::time::Instant;

static ENABLED: AtomicBool = AtomicBool::new(false);
static LAST_MS: AtomicU64 = AtomicU64::new(0);
static START: OnceLock<Instant> = OnceLock::new();

/// Turn progress lines on or off.
pub fn enable(on: bool) {
    START.get_or_init(Instant::now);
    ENABLED.store(on, Ordering::Relaxed);
}

/// Report `done` of `total` (`None`: open-ended) for `what`.
pub fn report(what: &str, done: usize, total: Option<usize>) {
    if !ENABLED.load(Ordering::Relaxed) {
        return;
    }
    let now = START.get_or_init(Instant::now).elapsed().as_millis() as u64;
    let last = LAST_MS.load(Ordering::Relaxed);
    if now < 2000 || now - last < 2000 {
        return;
    }
    if LAST_MS.compare_exchange(last, now, Ordering::Relaxed, Ordering::Relaxed).is_ok() {
        match total {
            Some(t) => eprintln!("{what} {done} of at most {t}"),
            None => eprintln!("{what}: {done} so far"),
        }
    }
}
