//! File helpers shared by every writer: outputs are written to a temporary file in the
//! destination folder and renamed into place, so a failure never leaves a half-written
//! output; sets of files are written into a temporary folder and moved in as a whole,
//! the manifest last; only regular files are ever replaced (a symlink's target is
//! written through, anything else refused); inputs are read with a size check before
//! anything is allocated from them.

use crate::error::{Error, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Largest input file we read whole into memory (4 GiB): a larger size read from a
/// header is taken as damage, not as a request to allocate.
pub const MAX_INPUT_BYTES: u64 = 4 << 30;

/// The marker in the names of our temporary files and folders:
/// `.{name}.probepack-{pid}.tmp`. A later run removes those whose process is gone
/// ([`remove_stale_temporaries`]).
const TEMP_MARK: &str = ".probepack-";

/// Temporary files and folders of this process that are not yet renamed into place:
/// [`remove_temporaries`] deletes them (a signal handler calls it before exiting).
static TEMPS: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

/// Folders already swept for stale temporaries by this process.
static SWEPT: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

/// Creates a temporary (`create` makes the file or folder at `p`) and registers it, under
/// the registry's lock: while [`exit_removing_temporaries`] holds that lock no new
/// temporary appears, so everything it removes is everything there is.
fn create_registered<T>(
    p: &Path,
    create: impl FnOnce(&Path) -> std::io::Result<T>,
) -> std::io::Result<T> {
    let mut t = TEMPS.lock().unwrap_or_else(|e| e.into_inner());
    let made = create(p)?;
    t.push(p.to_path_buf());
    Ok(made)
}

fn unregister(p: &Path) {
    let mut t = TEMPS.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(i) = t.iter().position(|q| q == p) {
        t.swap_remove(i);
    }
}

/// Creates a scratch file at `path` (a name with our marker, [`TEMP_MARK`]) that a
/// signal's cleanup removes with the other temporaries; [`remove_scratch`] deletes it.
pub(crate) fn create_scratch(path: &Path) -> std::io::Result<std::fs::File> {
    create_registered(path, |p| std::fs::File::create(p))
}

/// Whether `path` is one of this process's registered temporaries.
#[cfg(test)]
pub(crate) fn is_registered(path: &Path) -> bool {
    TEMPS
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .iter()
        .any(|q| q == path)
}

/// Removes a scratch file of [`create_scratch`] and forgets it.
pub(crate) fn remove_scratch(path: &Path) {
    let _ = std::fs::remove_file(path);
    unregister(path);
}

/// Removes every temporary file and folder this process has open (the outputs stay as
/// they were before the run). Returns how many it removed.
pub fn remove_temporaries() -> usize {
    let mut t = TEMPS.lock().unwrap_or_else(|e| e.into_inner());
    remove_listed(&mut t)
}

/// For a signal handler: removes this process's temporaries and exits with `code`,
/// holding the registry's lock to the end, so threads still writing can neither create
/// a new temporary nor finish one into place meanwhile.
pub fn exit_removing_temporaries(code: i32) -> ! {
    let mut t = TEMPS.lock().unwrap_or_else(|e| e.into_inner());
    remove_listed(&mut t);
    std::process::exit(code)
}

/// How often a folder's removal is retried: a thread may add a file to it between the
/// listing and the final `rmdir` of one attempt.
const REMOVE_ATTEMPTS: usize = 5;

fn remove_listed(list: &mut Vec<PathBuf>) -> usize {
    std::mem::take(list)
        .iter()
        .filter(|p| {
            if p.is_dir() {
                // Renamed first: a thread still writing into the folder by its path now
                // fails instead of adding files while it is being removed. The new name
                // keeps our marker, so a later run sweeps it if removal fails here.
                let doomed = p.with_file_name(format!(
                    ".removing{}",
                    p.file_name()
                        .map(|n| n.to_string_lossy())
                        .unwrap_or_default()
                ));
                let gone = if std::fs::rename(p, &doomed).is_ok() {
                    doomed
                } else {
                    p.to_path_buf()
                };
                (0..REMOVE_ATTEMPTS).any(|_| std::fs::remove_dir_all(&gone).is_ok())
            } else {
                std::fs::remove_file(p).is_ok()
            }
        })
        .count()
}

/// The process id in one of our temporary names, if `name` is one.
fn temp_pid(name: &str) -> Option<u32> {
    let rest = name.strip_suffix(".tmp")?;
    let (_, pid) = rest.rsplit_once(TEMP_MARK)?;
    name.starts_with('.').then_some(())?;
    pid.parse().ok()
}

/// Removes our temporaries in `dir` left by processes that no longer run (killed
/// runs), once per folder per process; returns what it removed. Where a process's
/// liveness cannot be told (no `/proc`), nothing is removed.
pub fn remove_stale_temporaries(dir: &Path) -> Vec<PathBuf> {
    {
        let mut swept = SWEPT.lock().unwrap_or_else(|e| e.into_inner());
        if swept.iter().any(|d| d == dir) {
            return Vec::new();
        }
        swept.push(dir.to_path_buf());
    }
    let proc_root = Path::new("/proc/self");
    if !proc_root.exists() {
        return Vec::new();
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut removed = Vec::new();
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = temp_pid(&name) else { continue };
        if pid == std::process::id() || Path::new(&format!("/proc/{pid}")).exists() {
            continue;
        }
        let p = e.path();
        let ok = match e.file_type() {
            Ok(t) if t.is_dir() => std::fs::remove_dir_all(&p).is_ok(),
            Ok(t) if t.is_file() => std::fs::remove_file(&p).is_ok(),
            _ => false,
        };
        if ok {
            removed.push(p);
        }
    }
    removed
}

/// True when `a` and `b` name the same existing file (same device and inode on Unix,
/// the same canonical path elsewhere), whatever the spelling of the paths.
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (std::fs::metadata(a), std::fs::metadata(b)) {
            (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
            (Ok(x), Ok(y)) => x == y,
            _ => false,
        }
    }
}

/// An error unless `output` is a different file from `input` (an output written over
/// its own input would destroy it).
pub fn ensure_not_input(input: &Path, output: &Path) -> Result<()> {
    if same_file(input, output) {
        return Err(Error::input(
            output,
            "",
            format!("an output path other than the input {}", input.display()),
            "the input file itself",
        ));
    }
    Ok(())
}

/// Where an output at `path` is written: `path` itself when nothing or a regular file
/// is there, the regular file a symlink leads to (the link is kept and its target
/// replaced), and an error for anything else (a folder, a FIFO, a device node, a
/// socket, a dangling link): those are never replaced.
pub fn output_target(path: &Path) -> Result<PathBuf> {
    let lmeta = match std::fs::symlink_metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(path.to_path_buf()),
        Err(e) => return Err(Error::io(path, e)),
    };
    let (meta, target) = if lmeta.file_type().is_symlink() {
        match std::fs::canonicalize(path) {
            Ok(t) => (std::fs::metadata(&t).map_err(|e| Error::io(&t, e))?, t),
            Err(_) => {
                return Err(Error::input(
                    path,
                    "",
                    "a regular file, nothing, or a symlink to a regular file",
                    "a dangling symlink",
                ))
            }
        }
    } else {
        (lmeta, path.to_path_buf())
    };
    if meta.is_file() {
        return Ok(target);
    }
    Err(Error::input(
        path,
        "",
        "a regular file or nothing (an output never replaces anything else)",
        kind_of(&meta),
    ))
}

fn kind_of(meta: &std::fs::Metadata) -> &'static str {
    let t = meta.file_type();
    if t.is_dir() {
        return "a folder";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_char_device() || t.is_block_device() {
            return "a device node";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    "not a regular file"
}

/// Writes `bytes` to `path` atomically: a temporary sibling file is written, flushed
/// and renamed over `path`. On error the temporary file is removed and `path` is left
/// as it was. A symlink at `path` is followed (its target is replaced, the link kept);
/// a folder, FIFO, device node or socket at `path` is refused ([`output_target`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Like [`write_atomic`], with the content produced by `fill` into a buffered writer.
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let target = output_target(path)?;
    if let Some(dir) = target.parent() {
        let dir = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        remove_stale_temporaries(dir);
    }
    let tmp = temp_sibling(&target);
    let result = (|| -> std::io::Result<()> {
        let file = create_registered(&tmp, |p| {
            std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(p)
        })?;
        let mut w = std::io::BufWriter::new(file);
        fill(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        std::fs::rename(&tmp, &target)
    })();
    unregister(&tmp);
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    Ok(())
}

fn temp_sibling(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    path.with_file_name(format!(".{name}{TEMP_MARK}{}.tmp", std::process::id()))
}

/// A set of output files (a packed volume: textures, validity, manifest) written into
/// a temporary folder beside them and moved into `dir` as a whole by
/// [`OutputSet::commit`]: the disk filling up or the process being killed while the set
/// is written leaves the previous set untouched. Dropped without a commit, the
/// temporary folder is removed.
pub struct OutputSet {
    dir: PathBuf,
    tmp: PathBuf,
    committed: bool,
}

impl OutputSet {
    /// Creates `dir` (if missing) and the temporary folder `dir/.{stem}.probepack-{pid}.tmp`,
    /// after removing stale temporaries of killed runs in `dir`.
    pub fn create(dir: &Path, stem: &str) -> Result<OutputSet> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        remove_stale_temporaries(dir);
        let tmp = dir.join(format!(".{stem}{TEMP_MARK}{}.tmp", std::process::id()));
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
        }
        create_registered(&tmp, |p| std::fs::create_dir(p)).map_err(|e| Error::io(&tmp, e))?;
        Ok(OutputSet {
            dir: dir.to_path_buf(),
            tmp,
            committed: false,
        })
    }

    /// The temporary folder the set is written into.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// Moves every file of the temporary folder into the destination folder, `last`
    /// (the manifest's file name) after all others, refusing first (before anything is
    /// moved) a destination that is one of `inputs` or is not a regular file. The old
    /// file named `last` is removed before the others are moved, so a reader never sees
    /// an old manifest over new files.
    pub fn commit(mut self, last: &str, inputs: &[&Path]) -> Result<()> {
        let mut names: Vec<String> = std::fs::read_dir(&self.tmp)
            .map_err(|e| Error::io(&self.tmp, e))?
            .map(|e| {
                e.map(|e| e.file_name().to_string_lossy().into_owned())
                    .map_err(|e| Error::io(&self.tmp, e))
            })
            .collect::<Result<_>>()?;
        names.sort();
        if let Some(i) = names.iter().position(|n| n == last) {
            let l = names.remove(i);
            names.push(l);
        }
        let mut targets = Vec::with_capacity(names.len());
        for n in &names {
            let dest = self.dir.join(n);
            for input in inputs {
                ensure_not_input(input, &dest)?;
            }
            targets.push(output_target(&dest)?);
        }
        let last_dest = self.dir.join(last);
        if let Ok(t) = output_target(&last_dest) {
            if t.is_file() {
                std::fs::remove_file(&t).map_err(|e| Error::io(&t, e))?;
            }
        }
        for (n, target) in names.iter().zip(&targets) {
            let from = self.tmp.join(n);
            if target.parent() == Some(self.dir.as_path()) || target == &self.dir.join(n) {
                std::fs::rename(&from, target).map_err(|e| Error::io(target, e))?;
            } else {
                // A symlink to a file elsewhere: replace its target through a sibling
                // temporary there (a rename across folders may cross file systems).
                let bytes = std::fs::read(&from).map_err(|e| Error::io(&from, e))?;
                write_atomic(target, &bytes)?;
            }
        }
        std::fs::remove_dir_all(&self.tmp).map_err(|e| Error::io(&self.tmp, e))?;
        unregister(&self.tmp);
        self.committed = true;
        Ok(())
    }
}

impl Drop for OutputSet {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.tmp);
            unregister(&self.tmp);
        }
    }
}

/// Reads a whole file, refusing files above [`MAX_INPUT_BYTES`].
pub fn read_file(path: &Path) -> Result<Vec<u8>> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    if meta.len() > MAX_INPUT_BYTES {
        return Err(Error::input(
            path,
            "",
            format!("a file of at most {MAX_INPUT_BYTES} bytes"),
            format!("{} bytes", meta.len()),
        ));
    }
    std::fs::read(path).map_err(|e| Error::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_and_leaves_no_temp() {
        let dir = std::env::temp_dir().join(format!("probepack-fsio-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.bin");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        let failed = write_atomic_with(&p, |_| Err(std::io::Error::other("boom")));
        assert!(failed.is_err());
        assert_eq!(
            std::fs::read(&p).unwrap(),
            b"two",
            "failed write kept the old file"
        );
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "no temporary file left: {names:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
