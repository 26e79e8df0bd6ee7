//! `probepack batch`: many jobs on all cores, with a content-addressed cache.
//!
//! A jobs file (`formats/batch.md`) lists `convert`, `pack`, `report` and `validate`
//! invocations. Each job is run as its own process of the tool (the caller supplies the
//! runner), so a job is the same deterministic, hermetic command line a build farm would
//! run, and one job's failure or crash cannot touch another. Jobs run `threads` at a
//! time; results come back in the jobs file's order.
//!
//! The cache key of a job is the SHA-256 of the tool's identity (the caller passes a
//! digest of its executable, so any rebuild invalidates), the command, its options, the
//! output path and the bytes of every input: the input file, the payload and validity
//! files a raw-layout description names, and for `validate` every file beside the
//! manifest. A job whose key has a record in the cache folder, and whose recorded outputs
//! are all present with their recorded digests, is skipped. Failed jobs are not
//! recorded.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Largest jobs file read (16 MiB): a larger one is damage, not a job list.
const MAX_JOBS_FILE: u64 = 16 << 20;

/// Cache folder used when the jobs file names none, beside the jobs file.
pub const DEFAULT_CACHE: &str = ".probepack-cache";

/// A command a job runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Command {
    /// `probepack convert INPUT -o OUTPUT ARGS…`
    Convert,
    /// `probepack pack INPUT -o OUTPUT ARGS…` (OUTPUT a folder)
    Pack,
    /// `probepack report INPUT -o OUTPUT ARGS…` (OUTPUT a folder)
    Report,
    /// `probepack validate INPUT MANIFEST ARGS…`
    Validate,
}

impl Command {
    fn name(self) -> &'static str {
        match self {
            Command::Convert => "convert",
            Command::Pack => "pack",
            Command::Report => "report",
            Command::Validate => "validate",
        }
    }
}

/// One job as written in the jobs file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct JobSpec {
    name: Option<String>,
    command: Command,
    input: PathBuf,
    output: Option<PathBuf>,
    manifest: Option<PathBuf>,
    #[serde(default)]
    args: Vec<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct JobsFile {
    cache: Option<PathBuf>,
    jobs: Vec<JobSpec>,
}

/// One job, its paths resolved against the jobs file's folder.
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    /// Name shown in the summary (the file's `name`, else `command input`).
    pub name: String,
    /// What it runs.
    pub command: Command,
    /// The input file.
    pub input: PathBuf,
    /// The output file or folder (`convert`, `pack`, `report`).
    pub output: Option<PathBuf>,
    /// The manifest (`validate`).
    pub manifest: Option<PathBuf>,
    /// Further options, passed as they are.
    pub args: Vec<String>,
}

impl Job {
    /// The tool's arguments for this job (after the program name).
    pub fn command_line(&self) -> Vec<std::ffi::OsString> {
        let mut v: Vec<std::ffi::OsString> =
            vec![self.command.name().into(), self.input.clone().into()];
        if let Some(m) = &self.manifest {
            v.push(m.clone().into());
        }
        if let Some(o) = &self.output {
            v.push("-o".into());
            v.push(o.clone().into());
        }
        v.extend(self.args.iter().map(Into::into));
        v
    }
}

/// A parsed jobs file.
#[derive(Debug, Clone, PartialEq)]
pub struct Jobs {
    /// The jobs, in file order.
    pub jobs: Vec<Job>,
    /// The cache folder.
    pub cache: PathBuf,
}

/// Reads and checks a jobs file: each job names an input; `convert`, `pack` and
/// `report` an output and no manifest; `validate` a manifest and no output; `args`
/// must not give the input, the output or the manifest again.
pub fn load(path: &Path) -> Result<Jobs> {
    let bytes = read_bounded(path, MAX_JOBS_FILE)?;
    let text = std::str::from_utf8(&bytes).map_err(|e| {
        Error::input(
            path,
            format!("byte {}", e.valid_up_to()),
            "UTF-8 JSON",
            "invalid UTF-8",
        )
    })?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let file: JobsFile = serde_json::from_str(text)
        .map_err(|e| crate::io::json_error(path, &e, "a jobs file (formats/batch.md)"))?;
    let base = path.parent().unwrap_or(Path::new(""));
    let resolve = |p: &Path| {
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            base.join(p)
        }
    };
    if file.jobs.is_empty() {
        return Err(Error::input(
            path,
            "jobs",
            "at least one job",
            "an empty list",
        ));
    }
    let mut jobs = Vec::with_capacity(file.jobs.len());
    for (i, j) in file.jobs.into_iter().enumerate() {
        let at = |field: &str| format!("jobs[{i}].{field}");
        let needs_output = j.command != Command::Validate;
        match (&j.output, needs_output) {
            (None, true) => {
                return Err(Error::input(
                    path,
                    at("output"),
                    "an output path",
                    "nothing",
                ))
            }
            (Some(_), false) => {
                return Err(Error::input(
                    path,
                    at("output"),
                    "no output for validate (it writes nothing)",
                    "an output",
                ))
            }
            _ => {}
        }
        match (&j.manifest, needs_output) {
            (None, false) => {
                return Err(Error::input(
                    path,
                    at("manifest"),
                    "a manifest path",
                    "nothing",
                ))
            }
            (Some(_), true) => {
                return Err(Error::input(
                    path,
                    at("manifest"),
                    format!("no manifest for {}", j.command.name()),
                    "a manifest",
                ))
            }
            _ => {}
        }
        if let Some(a) = j
            .args
            .iter()
            .find(|a| matches!(a.as_str(), "-o" | "--output") || a.starts_with("--output="))
        {
            return Err(Error::input(
                path,
                at("args"),
                "options other than the output (give it as \"output\")",
                a.clone(),
            ));
        }
        let name = j
            .name
            .clone()
            .unwrap_or_else(|| format!("{} {}", j.command.name(), j.input.display()));
        jobs.push(Job {
            name,
            command: j.command,
            input: resolve(&j.input),
            output: j.output.as_deref().map(resolve),
            manifest: j.manifest.as_deref().map(resolve),
            args: j.args,
        });
    }
    let cache = resolve(file.cache.as_deref().unwrap_or(Path::new(DEFAULT_CACHE)));
    Ok(Jobs { jobs, cache })
}

fn read_bounded(path: &Path, max: u64) -> Result<Vec<u8>> {
    let len = std::fs::metadata(path)
        .map_err(|e| Error::io(path, e))?
        .len();
    if len > max {
        return Err(Error::input(
            path,
            "",
            format!("a file of at most {max} bytes"),
            format!("{len} bytes"),
        ));
    }
    std::fs::read(path).map_err(|e| Error::io(path, e))
}

/// SHA-256 of a file's bytes, read in pieces.
pub fn file_digest(path: &Path) -> Result<[u8; 32]> {
    use std::io::Read;
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = f.read(&mut buf).map_err(|e| Error::io(path, e))?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(h.finalize().into())
}

fn hex(d: &[u8]) -> String {
    d.iter().map(|b| format!("{b:02x}")).collect()
}

fn put(h: &mut Sha256, bytes: &[u8]) {
    h.update((bytes.len() as u64).to_le_bytes());
    h.update(bytes);
}

/// The files whose bytes a job's result depends on.
fn job_inputs(job: &Job) -> Result<Vec<PathBuf>> {
    let mut v = vec![job.input.clone()];
    let len = std::fs::metadata(&job.input)
        .map_err(|e| Error::io(&job.input, e))?
        .len();
    // A raw-layout description is a small JSON file; larger inputs are data.
    let head = if len <= MAX_JOBS_FILE {
        std::fs::read(&job.input).map_err(|e| Error::io(&job.input, e))?
    } else {
        Vec::new()
    };
    if crate::io::detect(&job.input, &head) == Some(crate::io::FormatKind::RawLayout) {
        if let Ok(l) = crate::io::raw::parse_layout(&job.input, &head) {
            v.push(l.payload);
            v.extend(l.validity);
        }
    }
    if let Some(m) = &job.manifest {
        let dir = m
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let mut beside: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(|e| Error::io(dir, e))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_file())
            .collect();
        beside.sort();
        if !beside.contains(m) {
            beside.push(m.clone());
        }
        v.extend(beside);
    }
    Ok(v)
}

/// The cache key of `job` for a tool whose identity digest is `tool`.
pub fn job_key(job: &Job, tool: &[u8]) -> Result<String> {
    let mut h = Sha256::new();
    put(&mut h, b"probepack-batch-1");
    put(&mut h, tool);
    for a in job.command_line().iter().skip(1) {
        put(&mut h, a.as_encoded_bytes());
    }
    put(&mut h, job.command.name().as_bytes());
    for f in job_inputs(job)? {
        put(&mut h, f.as_os_str().as_encoded_bytes());
        put(&mut h, &file_digest(&f)?);
    }
    Ok(hex(&h.finalize()))
}

/// A cache record: the outputs a job wrote and their digests.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Record {
    outputs: Vec<(PathBuf, String)>,
}

/// Every file of an output (the file, or the files under a folder), sorted.
fn output_files(out: &Path) -> Vec<PathBuf> {
    fn walk(p: &Path, v: &mut Vec<PathBuf>) {
        if p.is_dir() {
            if let Ok(rd) = std::fs::read_dir(p) {
                for e in rd.flatten() {
                    walk(&e.path(), v);
                }
            }
        } else if p.is_file() {
            v.push(p.to_path_buf());
        }
    }
    let mut v = Vec::new();
    walk(out, &mut v);
    v.sort();
    v
}

fn record_path(cache: &Path, key: &str) -> PathBuf {
    cache.join(format!("{key}.json"))
}

/// Whether the cache holds `key` with every recorded output present and unchanged.
fn cached(cache: &Path, key: &str) -> bool {
    let Ok(bytes) = std::fs::read(record_path(cache, key)) else {
        return false;
    };
    let Ok(r) = serde_json::from_slice::<Record>(&bytes) else {
        return false;
    };
    !r.outputs.is_empty()
        && r.outputs
            .iter()
            .all(|(p, d)| file_digest(p).is_ok_and(|x| hex(&x) == *d))
}

fn store(cache: &Path, key: &str, job: &Job) -> Result<()> {
    let outputs = match &job.output {
        Some(o) => output_files(o),
        // validate writes nothing: its record stands for "passed with these inputs".
        None => vec![job.input.clone()],
    };
    let mut r = Record {
        outputs: Vec::new(),
    };
    for p in outputs {
        let d = file_digest(&p)?;
        r.outputs.push((p, hex(&d)));
    }
    std::fs::create_dir_all(cache).map_err(|e| Error::io(cache, e))?;
    let text = serde_json::to_vec_pretty(&r).map_err(|e| Error::Unsupported(e.to_string()))?;
    crate::fsio::write_atomic(&record_path(cache, key), &text)
}

/// How a job ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Ran and succeeded.
    Ran,
    /// Skipped: the cache held its outputs.
    Cached,
    /// Failed: what the job said (its error output, or why it could not start).
    Failed(String),
}

/// One job's result.
#[derive(Debug, Clone, PartialEq)]
pub struct JobResult {
    /// The job's name.
    pub name: String,
    /// How it ended.
    pub outcome: Outcome,
    /// Wall time, seconds (hashing included).
    pub seconds: f64,
}

/// Options of a batch run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatchOptions {
    /// Jobs at a time (at least 1).
    pub threads: usize,
    /// Consult and fill the cache.
    pub use_cache: bool,
}

/// Runs every job of `jobs`, `opts.threads` at a time, skipping those the cache holds.
/// `tool` identifies the tool (a digest of its executable); `run` runs one job and
/// returns its error text on failure; `done` is called as each job ends (from worker
/// threads). Results are in the jobs' order.
pub fn run(
    jobs: &Jobs,
    tool: &[u8],
    opts: BatchOptions,
    run: &(dyn Fn(&Job) -> std::result::Result<(), String> + Sync),
    done: &(dyn Fn(&JobResult) + Sync),
) -> Vec<JobResult> {
    let next = AtomicUsize::new(0);
    let results: Vec<std::sync::Mutex<Option<JobResult>>> = jobs
        .jobs
        .iter()
        .map(|_| std::sync::Mutex::new(None))
        .collect();
    let one = |job: &Job| -> Outcome {
        let key = if opts.use_cache {
            match job_key(job, tool) {
                Ok(k) => Some(k),
                Err(e) => return Outcome::Failed(e.to_string()),
            }
        } else {
            None
        };
        if let Some(k) = &key {
            if cached(&jobs.cache, k) {
                return Outcome::Cached;
            }
        }
        if let Err(e) = run(job) {
            return Outcome::Failed(e);
        }
        if let Some(k) = &key {
            if let Err(e) = store(&jobs.cache, k, job) {
                return Outcome::Failed(format!("ran, but the cache record failed: {e}"));
            }
        }
        Outcome::Ran
    };
    std::thread::scope(|s| {
        for _ in 0..opts.threads.max(1).min(jobs.jobs.len()) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(job) = jobs.jobs.get(i) else { break };
                let t = std::time::Instant::now();
                let outcome = one(job);
                let r = JobResult {
                    name: job.name.clone(),
                    outcome,
                    seconds: t.elapsed().as_secs_f64(),
                };
                done(&r);
                *results[i].lock().expect("no panic holds the lock") = Some(r);
            });
        }
    });
    results
        .into_iter()
        .map(|m| {
            m.into_inner()
                .expect("no panic holds the lock")
                .expect("every job ran")
        })
        .collect()
}
