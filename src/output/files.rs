//! The files of one run, written safely: all of them under temporary names
//! first, then renamed together under a folder lock, or none at all.
//!
//! * A destination that exists and is not a regular file (a folder, a
//!   device, a fifo, a socket) is refused, and so is a destination that is
//!   one of the run's inputs or another file of the same run.
//! * A symlink is written through: the file lands beside the link's target,
//!   replacing the target, and the link stays.
//! * An existing file keeps its permission bits (a rename replaces the
//!   inode, so hard links to the old file keep the old contents).
//! * Temporary names are `<stem>.tmp-<pid>.<ext>` in the destination's
//!   folder; they are removed when the run fails, on SIGINT, SIGTERM and
//!   SIGHUP (see `install_signal_cleanup`), and, if a run was killed with
//!   SIGKILL, by the next run that writes the same destination (a temp whose
//!   process no longer exists is stale).
//! * Renames happen under an exclusive lock on the destination folder, so
//!   concurrent runs to one output leave one run's complete set, never a
//!   mix.

use crate::error::{invalid, EtdeError};
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Temporary files of this process, removed on a terminating signal.
static TEMPS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn register(p: &Path) {
    if let Ok(mut v) = TEMPS.lock() {
        v.push(p.to_path_buf());
    }
}

fn unregister(p: &Path) {
    if let Ok(mut v) = TEMPS.lock() {
        v.retain(|q| q != p);
    }
}

/// On SIGINT, SIGTERM or SIGHUP: remove this process's temporary files and
/// exit with `128 + signal` (130, 143, 129), with a note to `progress`.
pub(crate) fn install_signal_cleanup(progress: crate::progress::Progress) {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(sig) = signals.forever().next() {
            if let Ok(v) = TEMPS.lock() {
                for p in v.iter() {
                    let _ = fs::remove_file(p);
                }
            }
            progress
                .note(&format!("etde: stopped by signal {sig}; temporary files removed, no output written"));
            std::process::exit(128 + sig);
        }
    });
}

/// How a temporary file beside its destination is named, and which
/// leftovers count as stale.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TempStyle {
    /// `<stem>.tmp-<pid>.<ext>`: a command's outputs (the extension kept,
    /// so a viewer opening it sees the right type).
    Visible,
    /// `.<name>.tmp-<host>-<pid>`: batch folders, which several hosts may
    /// share (only this host's dead processes' temporaries are stale).
    Hidden,
}

/// This machine's short host name (letters, digits and `-` only).
pub(crate) fn host() -> String {
    let raw = fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "host".into());
    let short = raw.trim().split('.').next().unwrap_or("host").to_string();
    let clean: String =
        short.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '-' }).collect();
    if clean.is_empty() {
        "host".into()
    } else {
        clean
    }
}

/// The suffix of this process's [`TempStyle::Hidden`] temporaries
/// (`.tmp-<host>-<pid>`).
pub(crate) fn tmp_suffix() -> String {
    format!(".tmp-{}-{}", host(), std::process::id())
}

/// The temporary path of `dest` for process `pid`.
fn tmp_name(dest: &Path, style: TempStyle, pid: u32) -> PathBuf {
    match style {
        TempStyle::Visible => {
            let stem =
                dest.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "etde".into());
            match dest.extension() {
                Some(ext) => dest.with_file_name(format!("{stem}.tmp-{pid}.{}", ext.to_string_lossy())),
                None => dest.with_file_name(format!("{stem}.tmp-{pid}")),
            }
        }
        TempStyle::Hidden => {
            let name = dest.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            dest.with_file_name(format!(".{name}.tmp-{}-{pid}", host()))
        }
    }
}

/// A process id that is not this process and no longer runs.
fn dead(pid: u32) -> bool {
    pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists()
}

/// Remove `<stem>.tmp-<pid>.<ext>` beside `dest` whose process is gone.
fn remove_stale(dest: &Path) {
    let Some(dir) = dest.parent().map(|d| if d.as_os_str().is_empty() { Path::new(".") } else { d }) else {
        return;
    };
    let stem = dest.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let ext = dest.extension().map(|e| format!(".{}", e.to_string_lossy())).unwrap_or_default();
    let prefix = format!("{stem}.tmp-");
    let Ok(entries) = fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(rest) = name.strip_prefix(&prefix).and_then(|r| r.strip_suffix(&ext)) else { continue };
        let Ok(pid) = rest.parse::<u32>() else { continue };
        let regular = e.file_type().map(|t| t.is_file()).unwrap_or(false);
        if regular && dead(pid) {
            tracing::info!(file = %name, "removing a stale temporary file of a killed run");
            let _ = fs::remove_file(e.path());
        }
    }
}

/// Remove [`TempStyle::Hidden`] temporaries left in `dir` by killed runs of
/// this host (their process is gone); other hosts' temporaries are left
/// alone.
pub(crate) fn remove_stale_temps(dir: &Path) {
    let mine = format!(".tmp-{}-", host());
    let Ok(entries) = fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(pos) = name.rfind(&mine) else { continue };
        let Ok(pid) = name[pos + mine.len()..].parse::<u32>() else { continue };
        if dead(pid) {
            let _ = fs::remove_file(e.path());
        }
    }
}

fn out_err(p: &Path, e: impl std::fmt::Display) -> EtdeError {
    EtdeError::Output { path: p.display().to_string(), msg: e.to_string() }
}

/// One file written under a temporary name beside its destination and
/// moved onto it by [`TempFile::commit`]: the one temp-then-rename path of
/// etde (a command's outputs through [`OutputSet`], batch part files and
/// manifests through `write_atomic` and the part writer). Dropped
/// uncommitted, it removes its temporary; while it exists a terminating
/// signal removes it too (see `install_signal_cleanup`).
#[derive(Debug)]
pub struct TempFile {
    dest: PathBuf,
    tmp: PathBuf,
    mode: Option<fs::Permissions>,
    committed: bool,
}

impl TempFile {
    /// The temporary of `dest` for this process, named in `style`.
    pub fn beside(dest: &Path, style: TempStyle) -> Self {
        let tmp = tmp_name(dest, style, std::process::id());
        register(&tmp);
        Self { dest: dest.to_path_buf(), tmp, mode: None, committed: false }
    }

    /// The temporary path to write.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// The destination.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// Move the temporary onto the destination (`sync`: `fsync` it first;
    /// a destination's permission bits recorded by [`OutputSet::plan`] are
    /// kept).
    pub fn commit(mut self, sync: bool) -> Result<(), EtdeError> {
        self.install(sync)
    }

    fn install(&mut self, sync: bool) -> Result<(), EtdeError> {
        if sync {
            fs::File::open(&self.tmp).and_then(|f| f.sync_all()).map_err(|e| out_err(&self.dest, e))?;
        }
        if let Some(m) = &self.mode {
            fs::set_permissions(&self.tmp, m.clone()).map_err(|e| out_err(&self.dest, e))?;
        }
        fs::rename(&self.tmp, &self.dest).map_err(|e| out_err(&self.dest, e))?;
        unregister(&self.tmp);
        self.committed = true;
        Ok(())
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if !self.committed {
            let _ = fs::remove_file(&self.tmp);
            unregister(&self.tmp);
        }
    }
}

/// Write `text` to `dest` through a hidden temporary beside it (synced,
/// then renamed).
pub(crate) fn write_atomic(dest: &Path, text: &str) -> Result<(), EtdeError> {
    let t = TempFile::beside(dest, TempStyle::Hidden);
    fs::write(t.path(), text).map_err(|e| out_err(dest, e))?;
    t.commit(true)
}

/// The destination's folder exists, is a folder, and takes a new file (a
/// probe at the temporary name, removed at once): otherwise bad input, in
/// words, before anything runs.
fn check_folder(dest: &Path, tmp: &Path, key: &str) -> Result<(), EtdeError> {
    let dir = match dest.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let shown = dest.display().to_string();
    let folder = dir.display().to_string();
    match fs::metadata(dir) {
        Ok(m) if m.is_dir() => {}
        Ok(_) => {
            return Err(invalid(key, &shown, &format!("a path in a folder; {folder} is not a folder")));
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(invalid(
                key,
                &shown,
                &format!(
                    "a path in an existing folder; output folder {folder} does not exist (create it first)"
                ),
            ));
        }
        Err(e) => {
            return Err(invalid(key, &shown, &format!("a path in a folder this run can use; {folder}: {e}")));
        }
    }
    match fs::OpenOptions::new().write(true).create_new(true).open(tmp) {
        Ok(f) => {
            drop(f);
            let _ = fs::remove_file(tmp);
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(()),
        Err(e) => {
            use std::io::ErrorKind as K;
            let why = match e.kind() {
                K::PermissionDenied => format!("output folder {folder} is not writable (permission denied)"),
                K::ReadOnlyFilesystem => format!("output folder {folder} is on a read-only file system"),
                K::NotFound => format!("output folder {folder} does not take new files"),
                _ => {
                    return Err(EtdeError::Output {
                        path: shown,
                        msg: format!("cannot create a file in {folder}: {e}"),
                    })
                }
            };
            Err(invalid(key, &shown, &format!("a path in a writable folder; {why}")))
        }
    }
}

/// Identity of an existing file (device, inode).
fn identity(p: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    fs::metadata(p).ok().map(|m| (m.dev(), m.ino()))
}

/// The output files of one run.
#[derive(Debug)]
pub struct OutputSet {
    files: Vec<TempFile>,
    inputs: Vec<PathBuf>,
}

impl OutputSet {
    /// A set whose files must differ from `inputs`.
    pub fn new(inputs: &[&Path]) -> Self {
        Self { files: Vec::new(), inputs: inputs.iter().map(|p| p.to_path_buf()).collect() }
    }

    /// Plan the output `dest` (`key` names it in errors: `-o`, or what the
    /// file is); returns the temporary path to write.
    pub fn plan(&mut self, dest: &Path, key: &str) -> Result<PathBuf, EtdeError> {
        let mut dest = dest.to_path_buf();
        // Write through symlinks (a chain of them), to the final target.
        for _ in 0..40 {
            match fs::symlink_metadata(&dest) {
                Ok(m) if m.file_type().is_symlink() => {
                    let target = fs::read_link(&dest).map_err(|e| out_err(&dest, e))?;
                    dest = match dest.parent() {
                        Some(dir) if target.is_relative() => dir.join(target),
                        _ => target,
                    };
                }
                _ => break,
            }
        }
        let shown = dest.display().to_string();
        let mut mode = None;
        match fs::symlink_metadata(&dest) {
            Ok(m) if m.file_type().is_file() => mode = Some(m.permissions()),
            Ok(m) => {
                let what =
                    if m.is_dir() { "a folder" } else { "not a regular file (a device, fifo or socket)" };
                return Err(invalid(key, &shown, &format!("a path to a regular file; {shown} is {what}")));
            }
            Err(_) => {}
        }
        if let Some(id) = identity(&dest) {
            if self.inputs.iter().any(|i| identity(i) == Some(id)) {
                return Err(invalid(
                    key,
                    &shown,
                    "a file other than the job's inputs (it would overwrite an input)",
                ));
            }
        }
        let same_as_planned = |p: &TempFile| {
            p.dest == dest
                || (identity(&p.dest).is_some() && identity(&p.dest) == identity(&dest))
                || (p.dest.canonicalize().ok().is_some()
                    && p.dest.canonicalize().ok() == dest.canonicalize().ok())
        };
        if let Some(p) = self.files.iter().find(|p| same_as_planned(p)) {
            return Err(invalid(
                key,
                &shown,
                &format!(
                    "a path different from the run's other output {} (choose another -o name)",
                    p.dest.display()
                ),
            ));
        }
        remove_stale(&dest);
        let tmp = tmp_name(&dest, TempStyle::Visible, std::process::id());
        check_folder(&dest, &tmp, key)?;
        let mut file = TempFile::beside(&dest, TempStyle::Visible);
        file.mode = mode;
        self.files.push(file);
        Ok(tmp)
    }

    /// The final path of the `k`-th planned file.
    pub fn dest(&self, k: usize) -> &Path {
        &self.files[k].dest
    }

    /// Move every file to its final name, together, under a lock on each
    /// destination folder; returns the final paths.
    pub fn commit(mut self) -> Result<Vec<PathBuf>, EtdeError> {
        let mut dirs: Vec<PathBuf> = self
            .files
            .iter()
            .map(|f| match f.dest.parent() {
                Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
                _ => PathBuf::from("."),
            })
            .collect();
        dirs.sort();
        dirs.dedup();
        let mut locks = Vec::new();
        for d in &dirs {
            let f = fs::File::open(d).map_err(|e| out_err(d, e))?;
            f.lock().map_err(|e| out_err(d, format!("cannot lock the output folder: {e}")))?;
            locks.push(f);
        }
        for f in &self.files {
            if !f.tmp.exists() {
                return Err(out_err(&f.dest, "its temporary file was not written"));
            }
        }
        let dests: Vec<PathBuf> = self.files.iter().map(|f| f.dest.clone()).collect();
        // Permissions first for every file, then the renames (as one step).
        for f in &self.files {
            if let Some(m) = &f.mode {
                fs::set_permissions(&f.tmp, m.clone()).map_err(|e| out_err(&f.dest, e))?;
            }
        }
        for mut f in std::mem::take(&mut self.files) {
            f.mode = None;
            f.install(false)?;
        }
        drop(locks);
        Ok(dests)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_temp_file_replaces_its_destination_only_when_committed() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("out.h5");
        fs::write(&dest, "old").unwrap();
        for style in [TempStyle::Visible, TempStyle::Hidden] {
            let t = TempFile::beside(&dest, style);
            fs::write(t.path(), "half").unwrap();
            drop(t);
            assert_eq!(fs::read_to_string(&dest).unwrap(), "old");
            assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1, "the temporary is removed");
        }
        let t = TempFile::beside(&dest, TempStyle::Visible);
        assert_eq!(t.path(), dir.path().join(format!("out.tmp-{}.h5", std::process::id())));
        fs::write(t.path(), "new").unwrap();
        t.commit(true).unwrap();
        assert_eq!(fs::read_to_string(&dest).unwrap(), "new");
        write_atomic(&dest, "text").unwrap();
        assert_eq!(fs::read_to_string(&dest).unwrap(), "text");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn hidden_temporaries_of_dead_processes_of_this_host_are_stale() {
        let dir = tempfile::tempdir().unwrap();
        let dead = dir.path().join(format!(".part.h5.tmp-{}-4194305", host()));
        let live = dir.path().join(format!(".part.h5{}", tmp_suffix()));
        let other = dir.path().join(".part.h5.tmp-otherhost-4194305");
        for p in [&dead, &live, &other] {
            fs::write(p, "x").unwrap();
        }
        remove_stale_temps(dir.path());
        assert!(!dead.exists() && live.exists() && other.exists());
    }
}
