//! `etde batch --slurm`: write a Slurm array script (one shard per task,
//! requeued on preemption or time limit) and a dependent merge script, and
//! submit them with `sbatch --parsable` (no libslurm: the scheduler's own
//! command-line tools).

use crate::error::{invalid, EtdeError};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Points per array task when `--tasks` is not given (array tasks cost
/// about 0.8 s each to start: pack many points per task).
pub(crate) const DEFAULT_POINTS_PER_TASK: usize = 256;
/// `MaxArraySize` when `scontrol show config` does not tell (Slurm's
/// default).
pub(crate) const DEFAULT_MAX_ARRAY_SIZE: usize = 1001;

/// What to submit.
#[derive(Debug, Clone)]
pub struct SlurmPlan {
    /// The `etde` binary the tasks run.
    pub etde: PathBuf,
    /// The batch folder (absolute).
    pub dir: PathBuf,
    /// The merged output (absolute).
    pub merged: PathBuf,
    /// Number of shards (array tasks in all).
    pub tasks: usize,
    /// Largest array task id + 1 the cluster accepts.
    pub max_array_size: usize,
    /// At most this many tasks at once (`%T`).
    pub array_limit: Option<usize>,
    /// Seconds before the time limit at which Slurm signals the batch
    /// shell (`--signal=B:USR1@margin`).
    pub signal_margin_s: u64,
    /// Extra arguments for every `sbatch` call.
    pub sbatch_args: Vec<String>,
    /// Job name.
    pub name: String,
    /// Worker threads per task (`--threads`; default: the task's CPUs).
    pub threads: Option<usize>,
}

/// Single-quote `s` for bash.
pub fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// Quote `s` for an `#SBATCH` line: sbatch splits those lines itself (not
/// bash), grouping characters in double quotes and taking a backslash as
/// escaping the next character, so `"` and `\` are escaped; `#` inside
/// the quotes is kept (outside it would start a comment).
pub(crate) fn sbatch_quote(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        if c == '"' || c == '\\' {
            out.push('\\');
        }
        out.push(c);
    }
    out.push('"');
    out
}

/// A literal folder in a Slurm file name pattern (`--output`): `%` is
/// doubled (`%%` is a `%`), so only the pattern's own `%A`, `%a`, `%j`
/// are replaced.
fn pattern_literal(s: &str) -> String {
    s.replace('%', "%%")
}

/// `MaxArraySize` from `scontrol show config` (None when scontrol is not
/// there or does not say).
pub(crate) fn max_array_size() -> Option<usize> {
    let out = Command::new("scontrol").args(["show", "config"]).output().ok()?;
    let text = String::from_utf8_lossy(&out.stdout);
    text.lines().find_map(|l| {
        let (k, v) = l.split_once('=')?;
        (k.trim() == "MaxArraySize").then(|| v.trim().parse().ok()).flatten()
    })
}

/// The arrays: `(offset, len)` pairs covering `0..tasks`, each with task
/// ids `0..len` below `max_array_size`.
pub fn arrays(tasks: usize, max_array_size: usize) -> Vec<(usize, usize)> {
    let per = max_array_size.max(1);
    (0..tasks).step_by(per).map(|o| (o, per.min(tasks - o))).collect()
}

impl SlurmPlan {
    /// Check the numbers.
    pub fn check(&self, points: usize) -> Result<(), EtdeError> {
        if self.tasks == 0 || self.tasks > points.max(1) {
            return Err(invalid(
                "--tasks",
                self.tasks,
                &format!("an integer in [1, {}] (the number of points)", points.max(1)),
            ));
        }
        if self.array_limit == Some(0) {
            return Err(invalid("--array-limit", 0, "an integer ≥ 1"));
        }
        if !(10..=86_400).contains(&self.signal_margin_s) {
            return Err(invalid("--signal-margin", self.signal_margin_s, "seconds in [10, 86400]"));
        }
        // An #SBATCH line is one line: a line break cannot be quoted there.
        let dir = self.dir.to_string_lossy();
        if dir.contains(['\n', '\r']) {
            return Err(invalid(
                "-o",
                format!("{dir:?}"),
                "a folder path without line breaks (Slurm reads each #SBATCH option from one line)",
            ));
        }
        if self.name.contains(['\n', '\r']) {
            return Err(invalid(
                "sweep file name",
                format!("{:?}", self.name),
                "a name without line breaks (it is the Slurm job name)",
            ));
        }
        Ok(())
    }

    fn logs(&self) -> PathBuf {
        self.dir.join("slurm").join("logs")
    }

    /// The array script for the shards `offset..offset+len`.
    pub(crate) fn array_script(&self, offset: usize, len: usize) -> String {
        let limit = self.array_limit.map(|t| format!("%{t}")).unwrap_or_default();
        let logs = self.logs();
        let threads = self.threads.map(|t| format!(" --threads {t}")).unwrap_or_default();
        format!(
            r#"#!/bin/bash
#SBATCH --job-name={job_name}
#SBATCH --array=0-{last}{limit}
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --signal=B:USR1@{margin}
#SBATCH --output={output}
# etde batch: shards {offset}..{end} of {tasks} (task id + {offset}).
# USR1 (time limit near) or TERM (preemption) is passed to etde, which
# writes what is complete and exits 75; the task is then requeued and the
# rerun resumes (completed points are skipped).
set -u
shard=$(( SLURM_ARRAY_TASK_ID + {offset} ))
echo "etde: shard $shard/{tasks} on $(hostname) (restart ${{SLURM_RESTART_COUNT:-0}})"
{etde} batch {manifest} -o {dir} --shard "$shard/{tasks}"{threads} --progress-every 30 &
pid=$!
trap 'kill -USR1 "$pid" 2>/dev/null' USR1 TERM
rc=0
while :; do
    wait "$pid"; rc=$?
    kill -0 "$pid" 2>/dev/null || break
done
if [ "$rc" -gt 128 ]; then wait "$pid"; rc=$?; fi
if [ "$rc" -eq 75 ]; then
    echo "etde: shard $shard stopped before its end; requeueing job $SLURM_JOB_ID"
    scontrol requeue "$SLURM_JOB_ID"
fi
exit "$rc"
"#,
            job_name = sbatch_quote(&self.name),
            last = len - 1,
            margin = self.signal_margin_s,
            output = sbatch_quote(&format!("{}/task-%A_%a.out", pattern_literal(&logs.to_string_lossy()))),
            end = offset + len - 1,
            tasks = self.tasks,
            etde = quote(&self.etde.to_string_lossy()),
            manifest = quote(&self.dir.join(super::run::MANIFEST).to_string_lossy()),
            dir = quote(&self.dir.to_string_lossy()),
        )
    }

    /// The merge script (run after every array task ended, `afterany`).
    pub(crate) fn merge_script(&self) -> String {
        format!(
            "#!/bin/bash\n#SBATCH --job-name={job_name}\n#SBATCH --output={output}\n\
             # etde merge: stack every shard's results (missing or failed points are listed).\n\
             set -u\n{etde} merge {dir} -o {out}\n",
            job_name = sbatch_quote(&format!("{}-merge", self.name)),
            output =
                sbatch_quote(&format!("{}/merge-%j.out", pattern_literal(&self.logs().to_string_lossy()))),
            etde = quote(&self.etde.to_string_lossy()),
            dir = quote(&self.dir.to_string_lossy()),
            out = quote(&self.merged.to_string_lossy()),
        )
    }

    /// The `sbatch` argument lists, in order: the arrays, then the merge
    /// (its dependency filled in at submission).
    pub(crate) fn sbatch_lines(&self) -> Vec<(String, String)> {
        let mut v: Vec<(String, String)> = arrays(self.tasks, self.max_array_size)
            .into_iter()
            .enumerate()
            .map(|(k, (o, l))| (format!("array-{k}.sh"), self.array_script(o, l)))
            .collect();
        v.push(("merge.sh".into(), self.merge_script()));
        v
    }
}

fn sbatch(args: &[String], script: &Path) -> Result<String, EtdeError> {
    let out = Command::new("sbatch").arg("--parsable").args(args).arg(script).output().map_err(|e| {
        EtdeError::Unsupported(format!(
            "cannot run sbatch ({e}): is Slurm installed here? (--dry-run prints the scripts)"
        ))
    })?;
    if !out.status.success() {
        return Err(EtdeError::Output {
            path: script.display().to_string(),
            msg: format!("sbatch refused it: {}", String::from_utf8_lossy(&out.stderr).trim()),
        });
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let id = text.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        return Err(EtdeError::Output {
            path: script.display().to_string(),
            msg: format!("sbatch printed no job id: {text:?}"),
        });
    }
    Ok(id)
}

/// Write the scripts into `<dir>/slurm/` and submit them; returns the
/// array job ids and the merge job id.
pub fn submit(plan: &SlurmPlan) -> Result<(Vec<String>, String), EtdeError> {
    let sdir = plan.dir.join("slurm");
    std::fs::create_dir_all(plan.logs())
        .map_err(|e| EtdeError::Output { path: sdir.display().to_string(), msg: e.to_string() })?;
    let mut paths = Vec::new();
    for (name, text) in plan.sbatch_lines() {
        let p = sdir.join(name);
        super::store::write_atomic(&p, &text)?;
        paths.push(p);
    }
    let merge = paths.pop().unwrap_or_default();
    let mut ids = Vec::new();
    for p in &paths {
        ids.push(sbatch(&plan.sbatch_args, p)?);
    }
    let mut margs = plan.sbatch_args.clone();
    margs.push(format!("--dependency=afterany:{}", ids.join(":")));
    let mid = sbatch(&margs, &merge)?;
    Ok((ids, mid))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(tasks: usize, max: usize) -> SlurmPlan {
        SlurmPlan {
            etde: PathBuf::from("/opt/etde it's/etde"),
            dir: PathBuf::from("/scratch/run"),
            merged: PathBuf::from("/scratch/run/merged.h5"),
            tasks,
            max_array_size: max,
            array_limit: Some(8),
            signal_margin_s: 120,
            sbatch_args: vec![],
            name: "etde-x".into(),
            threads: None,
        }
    }

    #[test]
    fn large_arrays_split_below_max_array_size() {
        assert_eq!(arrays(2500, 1001), vec![(0, 1001), (1001, 1001), (2002, 498)]);
        assert_eq!(arrays(4, 1001), vec![(0, 4)]);
        assert_eq!(arrays(4, 3), vec![(0, 3), (3, 1)]);
        let p = plan(2500, 1001);
        let lines = p.sbatch_lines();
        assert_eq!(lines.len(), 4);
        assert!(lines[2].1.contains("#SBATCH --array=0-497%8"), "{}", lines[2].1);
        assert!(lines[2].1.contains("shard=$(( SLURM_ARRAY_TASK_ID + 2002 ))"));
        assert!(lines[2].1.contains("--shard \"$shard/2500\""));
        assert!(lines[3].1.contains("merge '/scratch/run' -o '/scratch/run/merged.h5'"));
        assert!(lines[0].1.contains("'/opt/etde it'\\''s/etde' batch"), "{}", lines[0].1);
        assert!(p.check(2500).is_ok());
        assert!(p.check(100).is_err(), "more tasks than points");
    }

    /// What sbatch's own `#SBATCH` line splitter makes of a line (quotes
    /// group, a backslash escapes the next character, an unquoted `#`
    /// starts a comment), as in Slurm's `src/sbatch/opt.c`.
    fn sbatch_words(line: &str) -> Vec<String> {
        let mut words = Vec::new();
        let mut cur: Option<String> = None;
        let (mut quote, mut escape) = (None::<char>, false);
        for c in line.chars() {
            if escape {
                escape = false;
                cur.get_or_insert_with(String::new).push(c);
                continue;
            }
            match (c, quote) {
                ('\\', _) => escape = true,
                (q, Some(open)) if q == open => quote = None,
                (c, Some(_)) => cur.get_or_insert_with(String::new).push(c),
                ('"' | '\'', None) => {
                    quote = Some(c);
                    cur.get_or_insert_with(String::new);
                }
                ('#', None) => break,
                (c, None) if c.is_whitespace() => words.extend(cur.take()),
                (c, None) => cur.get_or_insert_with(String::new).push(c),
            }
        }
        words.extend(cur.take());
        words
    }

    #[test]
    fn sbatch_lines_quote_folders_with_spaces_quotes_and_percent_signs() {
        let mut p = plan(4, 1001);
        p.dir = PathBuf::from("/scratch/my run \"2\" #1 50%");
        p.name = "etde-my sweep".into();
        for (name, text) in p.sbatch_lines() {
            let line = text.lines().find(|l| l.starts_with("#SBATCH --output=")).unwrap();
            let words = sbatch_words(&line["#SBATCH".len()..]);
            let file = if name == "merge.sh" { "merge-%j.out" } else { "task-%A_%a.out" };
            assert_eq!(
                words,
                vec![format!("--output=/scratch/my run \"2\" #1 50%%/slurm/logs/{file}")],
                "{line}"
            );
            let line = text.lines().find(|l| l.starts_with("#SBATCH --job-name=")).unwrap();
            let words = sbatch_words(&line["#SBATCH".len()..]);
            assert!(words.len() == 1 && words[0].starts_with("--job-name=etde-my sweep"), "{line}");
        }
        p.dir = PathBuf::from("/scratch/a\nb");
        assert!(p.check(4).unwrap_err().to_string().contains("line breaks"));
    }
}
