//! The pipeline's error type: one typed error for the library, mapped to exit codes by the
//! `granrheo` binary (0 ok, 1 verification failed or some case failed, 2 usage or input error).

use std::fmt;
use std::path::PathBuf;

/// Boxed source error of a failed stage (engine, analysis or pipeline error).
pub type BoxedSource = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Everything that can go wrong in the pipeline.
#[derive(Debug)]
pub enum Error {
    /// Bad command line (message says what was expected).
    Usage(String),
    /// A manifest or other input file was refused before any work started.
    Input {
        /// File that was being read.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// A manifest failed validation (names file, line, key, value and allowed range).
    Manifest(crate::manifest::ManifestError),
    /// An operating-system I/O failure.
    Io {
        /// Path being worked on.
        path: PathBuf,
        /// What was being done (`"create"`, `"rename"`, …).
        action: &'static str,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A Parquet file could not be written or read, or has an unexpected schema.
    Parquet {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// A cache entry's `meta.toml` is unreadable or inconsistent.
    Meta {
        /// The meta file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// An artifact's bytes do not hash to what its `meta.toml` recorded.
    ChecksumMismatch {
        /// The altered file.
        file: PathBuf,
        /// blake3 recorded at write time (hex).
        expected: String,
        /// blake3 of the bytes on disk now (hex).
        actual: String,
    },
    /// A stage failed while computing one node.
    Stage {
        /// Stage name (`pack`, `shear`, …).
        stage: String,
        /// Node label (case id or campaign name).
        label: String,
        /// The node's key (hex).
        key: String,
        /// Why.
        source: BoxedSource,
    },
    /// Some nodes of a run failed (each was reported as it failed).
    NodesFailed {
        /// Number of failed nodes.
        failed: usize,
        /// Nodes skipped because an upstream node failed.
        skipped: usize,
    },
    /// `verify` found problems (each named in `problems`).
    VerifyFailed {
        /// One line per problem, naming the file.
        problems: Vec<String>,
    },
}

/// Result with the pipeline's error.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// Exit code for the `granrheo` binary: 1 for failed verification or failed cases, 2 for
    /// usage and input errors and for everything else that stopped the command.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::NodesFailed { .. }
            | Error::VerifyFailed { .. }
            | Error::ChecksumMismatch { .. } => 1,
            Error::Stage { .. } => 1,
            _ => 2,
        }
    }

    /// An I/O error with the path and action that failed.
    pub fn io(path: impl Into<PathBuf>, action: &'static str, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            action,
            source,
        }
    }

    /// A Parquet error naming the file.
    pub fn parquet(path: impl Into<PathBuf>, message: impl fmt::Display) -> Self {
        Error::Parquet {
            path: path.into(),
            message: message.to_string(),
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Usage(message) => write!(f, "{message}"),
            Error::Input { path, message } => write!(f, "{}: {message}", path.display()),
            Error::Manifest(e) => write!(f, "{e}"),
            Error::Io {
                path,
                action,
                source,
            } => {
                write!(f, "cannot {action} {}: {source}", path.display())
            }
            Error::Parquet { path, message } => {
                write!(f, "parquet file {}: {message}", path.display())
            }
            Error::Meta { path, message } => {
                write!(f, "cache metadata {}: {message}", path.display())
            }
            Error::ChecksumMismatch {
                file,
                expected,
                actual,
            } => write!(
                f,
                "checksum mismatch in {}: recorded blake3 {expected}, found {actual}",
                file.display()
            ),
            Error::Stage {
                stage,
                label,
                key,
                source,
            } => {
                if key.is_empty() {
                    write!(f, "{stage} failed for {label}: {source}")
                } else {
                    write!(
                        f,
                        "{stage} stage failed for {label} (key {}): {source}",
                        short_key(key)
                    )
                }
            }
            Error::NodesFailed { failed, skipped } => {
                write!(f, "{failed} node(s) failed")?;
                if *skipped > 0 {
                    write!(f, ", {skipped} skipped because an upstream node failed")?;
                }
                Ok(())
            }
            Error::VerifyFailed { problems } => {
                write!(f, "verification failed ({} problem(s)):", problems.len())?;
                for p in problems {
                    write!(f, "\n  {p}")?;
                }
                Ok(())
            }
        }
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Error::Io { source, .. } => Some(source),
            Error::Manifest(e) => Some(e),
            Error::Stage { source, .. } => Some(source.as_ref()),
            _ => None,
        }
    }
}

impl From<crate::manifest::ManifestError> for Error {
    fn from(e: crate::manifest::ManifestError) -> Self {
        Error::Manifest(e)
    }
}

/// The first 16 hex digits of a key, as shown in messages.
pub fn short_key(key: &str) -> &str {
    &key[..key.len().min(16)]
}
