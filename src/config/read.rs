//! Reading a job file from disk (`etde <command> job.toml`, a sweep's
//! `base`): a regular file of bounded size.

use crate::error::{invalid, EtdeError};
use std::path::Path;

/// Largest job file read (a job is a few kilobytes; this keeps `/dev/zero`
/// or a wrong file from being read into memory).
pub(crate) const MAX_JOB_BYTES: u64 = 16 << 20;

/// Read a job file: a regular file of at most `MAX_JOB_BYTES`.
pub fn read_job(p: &Path) -> Result<String, EtdeError> {
    use std::io::Read;
    let err = |source| EtdeError::ReadJob { path: p.display().to_string(), source };
    let meta = std::fs::metadata(p).map_err(err)?;
    if !meta.is_file() {
        return Err(invalid("job file", p.display(), "a regular file (not a folder, device or fifo)"));
    }
    let mut text = String::new();
    std::fs::File::open(p).map_err(err)?.take(MAX_JOB_BYTES + 1).read_to_string(&mut text).map_err(err)?;
    if text.len() as u64 > MAX_JOB_BYTES {
        return Err(invalid(
            "job file",
            format!("{} (over {} bytes)", p.display(), MAX_JOB_BYTES),
            "a job file of at most 16 MiB",
        ));
    }
    Ok(text)
}
