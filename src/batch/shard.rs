//! Shards: which points one task runs (`--shard i/n`, or a Slurm array
//! task's `SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN` of
//! `SLURM_ARRAY_TASK_COUNT`). Point `k` (row-major index) belongs to shard
//! `k mod n`: deterministic, and neighbouring points (often of similar
//! cost) spread over the tasks.

use crate::error::{invalid, EtdeError};

/// Shard `index` of `count` (0-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    index: usize,
    count: usize,
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Shard `index` of `count`, checked (`0 ≤ index < count`).
    pub fn new(index: usize, count: usize) -> Result<Self, EtdeError> {
        if count == 0 || index >= count {
            return Err(invalid("--shard", format!("{index}/{count}"), "i/n with n ≥ 1 and 0 ≤ i < n"));
        }
        Ok(Self { index, count })
    }

    /// Parse `i/n`.
    pub fn parse(s: &str) -> Result<Self, EtdeError> {
        let bad = || invalid("--shard", s, "i/n with n ≥ 1 and 0 ≤ i < n, e.g. 0/4");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        Self::new(i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?)
    }

    /// The shard of a Slurm array task, from `SLURM_ARRAY_TASK_ID`,
    /// `SLURM_ARRAY_TASK_COUNT` and `SLURM_ARRAY_TASK_MIN` (`None` outside
    /// an array task).
    pub(crate) fn from_env() -> Result<Option<Self>, EtdeError> {
        Self::from_vars(|k| std::env::var(k).ok())
    }

    /// [`Self::from_env`] with the variables from `get`.
    pub(crate) fn from_vars(get: impl Fn(&str) -> Option<String>) -> Result<Option<Self>, EtdeError> {
        let Some(id) = get("SLURM_ARRAY_TASK_ID") else { return Ok(None) };
        let num = |k: &str, v: &str| -> Result<usize, EtdeError> {
            v.trim().parse().map_err(|_| invalid(k, v, "a non-negative integer (set by Slurm)"))
        };
        let id = num("SLURM_ARRAY_TASK_ID", &id)?;
        let count = match get("SLURM_ARRAY_TASK_COUNT") {
            Some(c) => num("SLURM_ARRAY_TASK_COUNT", &c)?,
            None => {
                return Err(EtdeError::Missing {
                    key: "SLURM_ARRAY_TASK_COUNT".into(),
                    why: "SLURM_ARRAY_TASK_ID is set without it; pass --shard i/n".into(),
                })
            }
        };
        let min = match get("SLURM_ARRAY_TASK_MIN") {
            Some(m) => num("SLURM_ARRAY_TASK_MIN", &m)?,
            None => 0,
        };
        let index = id.checked_sub(min).ok_or_else(|| {
            invalid(
                "SLURM_ARRAY_TASK_ID",
                id,
                "at least SLURM_ARRAY_TASK_MIN (contiguous arrays; or pass --shard)",
            )
        })?;
        Self::new(index, count).map(Some).map_err(|_| {
            invalid(
                "SLURM_ARRAY_TASK_ID",
                format!("{id} (min {min}, count {count})"),
                "a contiguous array 0..count−1 (or pass --shard i/n)",
            )
        })
    }

    /// 0-based index.
    pub fn index(&self) -> usize {
        self.index
    }

    /// Number of shards.
    pub fn count(&self) -> usize {
        self.count
    }

    /// Whether point `k` belongs to this shard.
    pub(crate) fn owns(&self, k: usize) -> bool {
        k % self.count == self.index
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slurm_variables_give_the_shard() {
        let vars = |id: &'static str, count: Option<&'static str>, min: Option<&'static str>| {
            move |k: &str| match k {
                "SLURM_ARRAY_TASK_ID" => Some(id.to_string()),
                "SLURM_ARRAY_TASK_COUNT" => count.map(String::from),
                "SLURM_ARRAY_TASK_MIN" => min.map(String::from),
                _ => None,
            }
        };
        assert_eq!(Shard::from_vars(vars("3", Some("4"), None)).unwrap(), Some(Shard::new(3, 4).unwrap()));
        assert_eq!(
            Shard::from_vars(vars("12", Some("4"), Some("10"))).unwrap(),
            Some(Shard::new(2, 4).unwrap())
        );
        assert!(Shard::from_vars(vars("4", Some("4"), None)).is_err());
        assert!(Shard::from_vars(vars("1", None, None)).is_err());
        assert_eq!(Shard::from_vars(|_| None).unwrap(), None);
        assert!(Shard::parse("2/2").is_err());
        assert!(Shard::parse("x").is_err());
        assert_eq!(Shard::parse(" 1/3").unwrap().to_string(), "1/3");
        let s = Shard::new(1, 3).unwrap();
        assert_eq!((0..9).filter(|&k| s.owns(k)).collect::<Vec<_>>(), vec![1, 4, 7]);
    }
}
