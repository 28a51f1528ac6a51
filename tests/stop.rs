//! A run asked to stop (`Progress::with_stop`, what the Python package
//! sets on Ctrl-C) ends with `EtdeError::Interrupted` soon after, in each
//! long loop: delays, replications, the design's scan, order-n steps.

use etde::commands::{find, Context, Job, Options};
use etde::par::Par;
use etde::progress::Progress;
use etde::EtdeError;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

fn run(command: &str, text: &str, progress: &Progress) -> Result<(), EtdeError> {
    let cmd = find(command).expect("registered");
    let job = Job::parse(text.to_string(), None)?;
    let (prepared, _) = cmd.prepare_dyn(&job, &Options::default())?;
    prepared.run(Context { par: Par::Seq, progress }).map(drop)
}

fn stopped() -> Progress {
    Progress::off().with_stop(Arc::new(AtomicBool::new(true)))
}

#[test]
fn every_command_stops_when_asked_before_it_starts() {
    for name in ["evolve", "thresholds", "majorize", "region", "design", "simulate"] {
        let text = find(name).unwrap().spec().default_job.text;
        let r = run(name, text, &stopped());
        assert!(matches!(r, Err(EtdeError::Interrupted)), "{name}: {r:?}");
        // (The design takes seconds: the others show the flag is what stopped them.)
        if name != "design" {
            assert!(run(name, text, &Progress::off()).is_ok(), "{name} runs when not stopped");
        }
    }
}

#[test]
fn a_long_simulation_stops_within_a_second_of_the_flag() {
    let text = find("simulate").unwrap().spec().default_job.text;
    let mut table: toml::Table = text.parse().unwrap();
    let sim = table.get_mut("simulate").and_then(|v| v.as_table_mut()).unwrap();
    sim.insert("periods".into(), toml::Value::Integer(50_000_000));
    sim.insert("replications".into(), toml::Value::Integer(2));
    let text = toml::to_string(&table).unwrap();
    let flag = Arc::new(AtomicBool::new(false));
    let progress = Progress::off().with_stop(Arc::clone(&flag));
    let setter = std::thread::spawn({
        let flag = Arc::clone(&flag);
        move || {
            std::thread::sleep(Duration::from_millis(300));
            flag.store(true, Ordering::Relaxed);
            Instant::now()
        }
    });
    let r = run("simulate", &text, &progress);
    let ended = Instant::now();
    let set_at = setter.join().unwrap();
    assert!(matches!(r, Err(EtdeError::Interrupted)), "{r:?}");
    let latency = ended.saturating_duration_since(set_at);
    assert!(latency < Duration::from_secs(1), "stopped {latency:?} after the flag");
}
