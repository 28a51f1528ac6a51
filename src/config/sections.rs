//! Which sections (and loop-table keys) of a job file each command reads,
//! which it tolerates because the same job serves another command, and the
//! error for everything else: the one table of that rule ([`SECTIONS`]).
//!
//! A tolerated section is not an error; the CLI prints a note on stderr
//! naming it and the command that reads it (not with `-q`). Any other
//! section is refused (exit 2) with the list of sections the command reads.

use super::job::{JobFile, SystemSpec};
use crate::error::{invalid, EtdeError};

/// The rule of one command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CommandSections {
    /// The command (`evolve`, `thresholds`, …).
    pub command: &'static str,
    /// Sections it reads.
    pub reads: &'static [&'static str],
    /// Sections it tolerates, each with the command that reads it.
    pub tolerates: &'static [(&'static str, &'static str)],
    /// Keys of `[system]` / `[[systems]]` tables it reads.
    pub system_reads: &'static [&'static str],
    /// Loop-table keys it tolerates, each with the command that reads it.
    pub system_tolerates: &'static [(&'static str, &'static str)],
}

/// The simulation's plant keys (`B`, the LQ costs, the gain).
const SIM_KEYS: &[(&str, &str)] =
    &[("B", "simulate"), ("Q", "simulate"), ("R", "simulate"), ("L", "simulate")];

/// Every command's sections. `batch` and `merge` read sweep files and
/// batch folders, not job files.
pub(crate) const SECTIONS: &[CommandSections] = &[
    CommandSections {
        command: "evolve",
        reads: &["system", "systems", "network", "thresholds", "numerics", "output"],
        tolerates: &[("simulate", "simulate"), ("majorize", "majorize")],
        system_reads: &["A", "noise_cov", "thresholds", "count", "trigger_weight"],
        system_tolerates: SIM_KEYS,
    },
    CommandSections {
        command: "majorize",
        reads: &["system", "systems", "network", "thresholds", "numerics", "output", "majorize"],
        tolerates: &[("simulate", "simulate")],
        system_reads: &["A", "noise_cov", "thresholds", "count", "trigger_weight"],
        system_tolerates: SIM_KEYS,
    },
    CommandSections {
        command: "thresholds",
        reads: &["system", "systems", "network", "policy", "thresholds", "numerics", "output"],
        tolerates: &[("simulate", "simulate"), ("design", "design"), ("rates", "rate")],
        system_reads: &["A", "noise_cov", "policy", "count", "trigger_weight"],
        system_tolerates: SIM_KEYS,
    },
    CommandSections {
        command: "region",
        reads: &["system", "network", "region", "numerics"],
        tolerates: &[],
        system_reads: &["A", "noise_cov"],
        system_tolerates: &[],
    },
    CommandSections {
        command: "design",
        reads: &["system", "systems", "network", "policy", "numerics", "design", "simulate"],
        tolerates: &[("thresholds", "thresholds"), ("output", "thresholds"), ("rates", "rate")],
        system_reads: &["A", "noise_cov", "policy", "count", "B", "Q", "R", "L"],
        system_tolerates: &[("trigger_weight", "evolve")],
    },
    CommandSections {
        command: "rate",
        reads: &["system", "network", "rates", "numerics"],
        tolerates: &[
            ("policy", "thresholds"),
            ("design", "design"),
            ("simulate", "simulate"),
            ("output", "thresholds"),
        ],
        system_reads: &["A", "noise_cov"],
        system_tolerates: SIM_KEYS,
    },
    CommandSections {
        command: "simulate",
        reads: &["system", "systems", "network", "policy", "thresholds", "simulate", "numerics"],
        tolerates: &[("output", "thresholds"), ("majorize", "majorize"), ("design", "design")],
        system_reads: &["A", "noise_cov", "B", "Q", "R", "L", "count", "policy", "thresholds"],
        system_tolerates: &[("trigger_weight", "evolve")],
    },
];

/// The sections present in a job file, in file-format order.
pub(super) fn present_sections(job: &JobFile) -> Vec<&'static str> {
    // Destructured so that a new section cannot be missed here.
    let JobFile {
        system,
        systems,
        network,
        policy,
        thresholds,
        simulate,
        numerics,
        majorize,
        region,
        output,
        design,
        rates,
    } = job;
    [
        ("system", system.is_some()),
        ("systems", systems.is_some()),
        ("network", network.is_some()),
        ("policy", policy.is_some()),
        ("thresholds", thresholds.is_some()),
        ("simulate", simulate.is_some()),
        ("numerics", numerics.is_some()),
        ("majorize", majorize.is_some()),
        ("region", region.is_some()),
        ("output", output.is_some()),
        ("design", design.is_some()),
        ("rates", rates.is_some()),
    ]
    .into_iter()
    .filter_map(|(k, on)| on.then_some(k))
    .collect()
}

/// The keys present in one loop table.
pub(super) fn present_system_keys(s: &SystemSpec) -> Vec<&'static str> {
    let SystemSpec { a, noise_cov, b, policy, thresholds, q_cost, r_cost, gain, count, trigger_weight } = s;
    [
        ("A", a.is_some()),
        ("noise_cov", noise_cov.is_some()),
        ("B", b.is_some()),
        ("policy", policy.is_some()),
        ("thresholds", thresholds.is_some()),
        ("Q", q_cost.is_some()),
        ("R", r_cost.is_some()),
        ("L", gain.is_some()),
        ("count", count.is_some()),
        ("trigger_weight", trigger_weight.is_some()),
    ]
    .into_iter()
    .filter_map(|(k, on)| on.then_some(k))
    .collect()
}

/// The rule of `command`.
pub(crate) fn sections_of(command: &str) -> Option<&'static CommandSections> {
    SECTIONS.iter().find(|c| c.command == command)
}

/// Check a job's sections and loop-table keys against `command`'s rule:
/// an error naming the first section (or key) it neither reads nor
/// tolerates, else the notes for the tolerated ones (one line each).
pub fn check_sections(job: &JobFile, command: &str) -> Result<Vec<String>, EtdeError> {
    let Some(rule) = sections_of(command) else {
        return Ok(Vec::new());
    };
    let mut notes = Vec::new();
    let list = |v: &[&str]| v.iter().map(|s| format!("[{s}]")).collect::<Vec<_>>().join(", ");
    for sec in present_sections(job) {
        if rule.reads.contains(&sec) {
            continue;
        }
        if let Some((_, by)) = rule.tolerates.iter().find(|(s, _)| *s == sec) {
            notes.push(format!(
                "note: [{sec}] is not read by `{command}` (it serves `etde {by}` on the same job); ignored"
            ));
            continue;
        }
        return Err(invalid(
            &sec_key(sec),
            crate::error::GIVEN,
            &format!(
                "not read by `{command}`, which reads {}{}; remove it",
                list(rule.reads),
                tolerated_words(rule.tolerates)
            ),
        ));
    }
    let tables: Vec<(&SystemSpec, String)> = match (&job.system, &job.systems) {
        (Some(s), _) => vec![(s, "system".to_string())],
        (None, Some(v)) => v.iter().enumerate().map(|(i, s)| (s, format!("systems.{}", i + 1))).collect(),
        _ => vec![],
    };
    let mut noted: Vec<&str> = Vec::new();
    for (s, table) in &tables {
        for key in present_system_keys(s) {
            if rule.system_reads.contains(&key) {
                continue;
            }
            if let Some((_, by)) = rule.system_tolerates.iter().find(|(k, _)| *k == key) {
                if !noted.contains(&key) {
                    noted.push(key);
                    notes.push(format!(
                        "note: {table}.{key} is not read by `{command}` (it serves `etde {by}` on the same job); \
                         ignored"
                    ));
                }
                continue;
            }
            return Err(invalid(
                &format!("{table}.{key}"),
                crate::error::GIVEN,
                &format!(
                    "not read by `{command}`, whose loop tables take {}; remove it",
                    rule.system_reads.join(", ")
                ),
            ));
        }
    }
    Ok(notes)
}

fn sec_key(sec: &str) -> String {
    format!("[{sec}]")
}

fn tolerated_words(t: &[(&str, &str)]) -> String {
    if t.is_empty() {
        String::new()
    } else {
        let v: Vec<String> = t.iter().map(|(s, by)| format!("[{s}] (for `{by}`)")).collect();
        format!(" and tolerates {}", v.join(", "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_command_with_a_job_file_has_a_rule() {
        for c in ["evolve", "thresholds", "majorize", "region", "design", "simulate"] {
            assert!(sections_of(c).is_some(), "{c}");
        }
    }

    #[test]
    fn no_section_is_both_read_and_tolerated() {
        for c in SECTIONS {
            for (s, by) in c.tolerates {
                assert!(!c.reads.contains(s), "{}: {s}", c.command);
                assert_ne!(*by, c.command);
                let reader = sections_of(by).expect("a command");
                assert!(reader.reads.contains(s), "{}: [{s}] is said to serve `{by}`", c.command);
            }
            for (k, by) in c.system_tolerates {
                assert!(!c.system_reads.contains(k), "{}: {k}", c.command);
                let reader = sections_of(by).expect("a command");
                assert!(reader.system_reads.contains(k), "{}: {k} is said to serve `{by}`", c.command);
            }
        }
    }
}
