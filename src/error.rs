//! The crate's typed error, and the one place where native exceptions become it.

use std::path::PathBuf;

/// Result alias used across the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong in avplug's library.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A parameter or input value is out of range, non-finite, empty or degenerate.
    #[error("invalid {what}: {problem}")]
    InvalidInput {
        /// The input, named as the caller knows it (e.g. "ray direction", "polygon").
        what: String,
        /// What is wrong with it.
        problem: String,
    },
    /// A native library reported a failure that is not a validation problem.
    #[error("{library}: {message}")]
    Native {
        /// Which library ("octomap", "cgal", "opencv", "embree").
        library: &'static str,
        /// The library's own message.
        message: String,
    },
    /// Reading or writing a file failed. The message holds the I/O error's,
    /// so it is not also given as the error's source (which would print it
    /// a second time, alone, under "Caused by").
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying I/O error.
        error: std::io::Error,
    },
    /// A file was read but its contents are malformed.
    #[error("{}: {problem}", path.display())]
    BadFile {
        /// The file.
        path: PathBuf,
        /// What is wrong with it (with a line or field where known).
        problem: String,
    },
    /// Drawing or encoding a figure failed.
    #[error("figure {}: {message}", path.display())]
    Figure {
        /// The figure file.
        path: PathBuf,
        /// The plotting library's message.
        message: String,
    },
    /// A mesh is unusable for what was asked of it (not watertight, degenerate, ...).
    #[error("mesh {name}: {problem}")]
    Mesh {
        /// The mesh's file or built-in name.
        name: String,
        /// The defect.
        problem: String,
    },
    /// A viewer recording could not be opened or written.
    #[error("rerun {target}: {message}")]
    Viewer {
        /// The recording file, or "viewer".
        target: String,
        /// What went wrong.
        message: String,
    },
    /// An error while working on one item of many (a scene of a survey), named.
    #[error("{context}: {error}")]
    In {
        /// What was being worked on ("surveying tabletop tier 1 scene 0").
        context: String,
        /// What went wrong.
        error: Box<Error>,
    },
    /// A step was asked of a rollout trace that does not hold it.
    #[error("step {step} is beyond the trace {}: it holds steps 0 to {last}", path.display())]
    StepNotInTrace {
        /// The trace file.
        path: PathBuf,
        /// The step asked for.
        step: usize,
        /// The last step the trace holds.
        last: usize,
    },
}

impl Error {
    /// An [`Error::InvalidInput`].
    pub fn invalid(what: impl Into<String>, problem: impl Into<String>) -> Self {
        Error::InvalidInput { what: what.into(), problem: problem.into() }
    }

    /// This error, said to have happened while `context`.
    pub fn context(self, context: impl Into<String>) -> Self {
        Error::In { context: context.into(), error: Box::new(self) }
    }

    /// An [`Error::Io`] for `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), error: source }
    }

    /// An [`Error::BadFile`] for `path`.
    pub fn bad_file(path: impl Into<PathBuf>, problem: impl Into<String>) -> Self {
        Error::BadFile { path: path.into(), problem: problem.into() }
    }

    /// Converts a native exception. Shims signal validation failures with a
    /// message of the form `invalid input: <what>: <problem>`; everything else
    /// is the library's own failure.
    #[cfg(feature = "native")]
    pub(crate) fn from_native(library: &'static str, e: cxx::Exception) -> Self {
        let msg = e.what();
        if let Some(rest) = msg.strip_prefix("invalid input: ") {
            let (what, problem) = rest.split_once(": ").unwrap_or((rest, "rejected"));
            return Error::invalid(what, problem);
        }
        Error::Native { library, message: msg.to_string() }
    }
}

/// Checks that every value is finite, naming the input otherwise.
pub fn ensure_finite(what: &str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(Error::invalid(what, format!("component {i} is {} (must be finite)", values[i]))),
    }
}
