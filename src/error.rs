//! Errors, sorted by who is at fault (the image-rs way): the input (a damaged or
//! mis-described file, a bad argument), a limit of ours (unsupported but valid), the
//! numerics (a solve that cannot give a meaningful answer), or the machine (I/O).

use std::fmt;
use std::path::{Path, PathBuf};

/// Where in an input something went wrong: a file (or `<arg>` for a command-line
/// value) and a position inside it (byte offset, line, JSON path, probe index...).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    /// The file, or a pseudo-name such as `<argument --budget>`.
    pub file: PathBuf,
    /// Human-readable position: `byte 1024`, `line 3`, `probe 17, coefficient 4`.
    pub position: String,
}

impl Location {
    /// A location in `file` at `position`.
    pub fn new(file: impl AsRef<Path>, position: impl Into<String>) -> Self {
        Location {
            file: file.as_ref().to_path_buf(),
            position: position.into(),
        }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.position.is_empty() {
            write!(f, "{}", self.file.display())
        } else {
            write!(f, "{}: {}", self.file.display(), self.position)
        }
    }
}

/// What to do with NaN and ±Inf in input data: one policy for the readers (probe data,
/// environment maps), the texture encoders and the stability battery.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum NonFinitePolicy {
    /// Refuse the data: [`Error::NonFinite`] naming the file (or texture) and the first
    /// such value (the default).
    #[default]
    Reject,
    /// Replace every non-finite value by 0 and count the replacements.
    Zero,
}

impl NonFinitePolicy {
    /// The policy applied to `values`: under `Zero` every NaN and ±Inf becomes 0 and
    /// the number replaced is returned; under `Reject` nothing changes and the first
    /// non-finite value comes back as `Err((index, value))`, for the caller's error
    /// naming its position. The one implementation: the probe readers
    /// (`probe::ProbeSet::new_checked`), the environment-map readers and
    /// `stability::sanitize` (which the stability battery checks) all run it.
    pub fn apply(self, values: &mut [f32]) -> std::result::Result<u64, (usize, f32)> {
        let mut replaced = 0;
        for (i, v) in values.iter_mut().enumerate() {
            if !v.is_finite() {
                match self {
                    NonFinitePolicy::Reject => return Err((i, *v)),
                    NonFinitePolicy::Zero => {
                        *v = 0.0;
                        replaced += 1;
                    }
                }
            }
        }
        Ok(replaced)
    }
}

/// Every error the library returns.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The input is damaged or does not say what it should: the user's (or the file
    /// writer's) fault. Names the file, the position and what was expected.
    #[error("{at}: expected {expected}, found {found}")]
    Input {
        /// Where.
        at: Location,
        /// What a valid input has there.
        expected: String,
        /// What was there instead.
        found: String,
    },
    /// A value that is not finite where finite values are required, with the policy
    /// that would accept it.
    #[error(
        "{at}: found {found}; pass --sanitize to replace non-finite values with 0 and count them"
    )]
    NonFinite {
        /// Where.
        at: Location,
        /// `NaN`, `inf`, `-inf`.
        found: String,
    },
    /// A valid request we do not support (yet).
    #[error("unsupported: {0}")]
    Unsupported(String),
    /// A name (basis, format, profile) that is not known.
    #[error("unknown {kind} '{name}'; known: {known}")]
    UnknownName {
        /// What kind of name (`basis`, `format`, ...).
        kind: &'static str,
        /// The name given.
        name: String,
        /// The accepted names, comma separated.
        known: String,
    },
    /// A numerical routine could not produce a meaningful answer.
    #[error("numerical failure: {0}")]
    Numeric(String),
    /// An operating-system I/O error on a named file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
}

/// Names joined for an [`Error::UnknownName`] or a help text: `a, b, c`.
pub fn join_names<'a>(names: impl IntoIterator<Item = &'a str>) -> String {
    names.into_iter().collect::<Vec<_>>().join(", ")
}

/// Result with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An [`Error::Input`] at `file`/`position`.
    pub fn input(
        file: impl AsRef<Path>,
        position: impl Into<String>,
        expected: impl Into<String>,
        found: impl Into<String>,
    ) -> Self {
        Error::Input {
            at: Location::new(file, position),
            expected: expected.into(),
            found: found.into(),
        }
    }

    /// An [`Error::Io`] on `path`.
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.as_ref().to_path_buf(),
            source,
        }
    }
}
