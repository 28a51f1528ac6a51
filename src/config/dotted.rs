//! Dotted-key editing of a job table (`systems.2.policy.eta`): how
//! `etde batch` sweeps a key and `etde design` sets its variables. A numeric
//! part is a 1-based index into a list.

use crate::error::{invalid, EtdeError};
use toml::{Table, Value};

/// Set the dotted key `key` of `job` to `value`: a numeric part is a
/// 1-based index into a list (`systems.2.A`: the second loop's `A`);
/// missing tables are created.
pub fn set_dotted(job: &mut Table, key: &str, value: Value) -> Result<(), EtdeError> {
    let parts: Vec<&str> = key.split('.').collect();
    let (first, rest) = parts.split_first().ok_or_else(|| invalid("sweep", "\"\"", "a dotted job key"))?;
    if rest.is_empty() {
        job.insert(first.to_string(), value);
        return Ok(());
    }
    let slot = job.entry(first.to_string()).or_insert_with(|| Value::Table(Table::new()));
    set_in(slot, key, &parts, 1, value)
}

fn set_in(cur: &mut Value, key: &str, parts: &[&str], i: usize, value: Value) -> Result<(), EtdeError> {
    let k = format!("sweep.\"{key}\"");
    let above = parts[..i].join(".");
    let part = parts[i];
    let last = i + 1 == parts.len();
    let next = match cur {
        Value::Table(t) => {
            if last {
                t.insert(part.to_string(), value);
                return Ok(());
            }
            t.entry(part.to_string()).or_insert_with(|| Value::Table(Table::new()))
        }
        Value::Array(a) => {
            let Ok(n) = part.parse::<usize>() else {
                return Err(invalid(
                    &k,
                    format!("(`{above}` is a list)"),
                    "a 1-based index after a list, e.g. systems.2.A",
                ));
            };
            if n == 0 || n > a.len() {
                return Err(invalid(
                    &k,
                    format!("(index {n} of `{above}`)"),
                    &format!("an index in [1, {}]", a.len()),
                ));
            }
            if last {
                a[n - 1] = value;
                return Ok(());
            }
            &mut a[n - 1]
        }
        other => {
            return Err(invalid(
                &k,
                format!("(`{above}` = {other})"),
                &format!("a table or a list at `{above}`"),
            ));
        }
    };
    set_in(next, key, parts, i + 1, value)
}

/// Whether a dotted key (1-based list indices) is present in `t`.
pub fn has_dotted(t: &Table, key: &str) -> bool {
    let mut cur = Some(t);
    let mut parts = key.split('.').peekable();
    let mut list: Option<&Vec<Value>> = None;
    while let Some(p) = parts.next() {
        let v = match (cur, list) {
            (Some(t), _) => t.get(p),
            (None, Some(a)) => p.parse::<usize>().ok().and_then(|i| i.checked_sub(1)).and_then(|i| a.get(i)),
            _ => None,
        };
        let Some(v) = v else { return false };
        if parts.peek().is_none() {
            return true;
        }
        (cur, list) = (v.as_table(), v.as_array());
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dotted_keys_reach_tables_and_list_entries() {
        let mut job: Table =
            "[system]\nA = 1.0\n[[systems]]\nA = 1.0\n[[systems]]\nA = 2.0\n".parse().unwrap();
        set_dotted(&mut job, "system.A", Value::Float(3.0)).unwrap();
        set_dotted(&mut job, "systems.2.A", Value::Float(4.0)).unwrap();
        set_dotted(&mut job, "numerics.grid.points", Value::Integer(64)).unwrap();
        assert_eq!(job["system"]["A"].as_float(), Some(3.0));
        assert_eq!(job["systems"][1]["A"].as_float(), Some(4.0));
        assert_eq!(job["systems"][0]["A"].as_float(), Some(1.0));
        assert_eq!(job["numerics"]["grid"]["points"].as_integer(), Some(64));
        let e = set_dotted(&mut job, "systems.3.A", Value::Float(1.0)).unwrap_err().to_string();
        assert!(e.contains("systems.3.A") && e.contains("[1, 2]"), "{e}");
        let e = set_dotted(&mut job, "systems.x.A", Value::Float(1.0)).unwrap_err().to_string();
        assert!(e.contains("1-based index"), "{e}");
        let e = set_dotted(&mut job, "system.A.x", Value::Float(1.0)).unwrap_err().to_string();
        assert!(e.contains("a table or a list at `system.A`"), "{e}");
    }

    #[test]
    fn dotted_keys_are_found_where_present() {
        let job: Table = "[policy]\np_event = 0.5\n[[systems]]\nA = 1.0\n".parse().expect("toml");
        assert!(has_dotted(&job, "policy.p_event"));
        assert!(has_dotted(&job, "systems.1.A"));
        assert!(!has_dotted(&job, "systems.2.A"));
        assert!(!has_dotted(&job, "systems.0.A"));
        assert!(!has_dotted(&job, "policy.eta"));
    }
}
