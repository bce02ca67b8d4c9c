//! Errors of configuration: [`Invalid`], a value refused at a key path (before anyone knows where
//! that key was written), and [`ConfigError`], the same located — in a file at line and column,
//! or at the command-line argument that set it.

use std::fmt;

use super::key_path::KeyPath;
use super::source::ReadError;

/// The error that made a value unusable, when another crate's check refused it (a graph, an LQ
/// design, the renderer's limits): kept as the cause, never flattened into the message.
pub type Cause = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Where a value came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Origin {
    /// Written in a file (or an embedded default) at a 1-based line and column.
    File {
        /// The file as given (clipped), or the embedded default's name.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column, in characters.
        column: usize,
    },
    /// Given as an argument (`--set tracking.rho=2`, `--noise-var`, a Python keyword).
    Argument(String),
    /// Nobody wrote it: a default of the document named here.
    Default(String),
}

impl fmt::Display for Origin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Origin::File { file, line, column } => write!(f, "{file}:{line}:{column}"),
            Origin::Argument(a) | Origin::Default(a) => f.write_str(a),
        }
    }
}

/// `key: ` for a key path (clipped: a key is user input), nothing for the document itself.
fn key_colon(key: &KeyPath) -> String {
    if key.is_root() {
        String::new()
    } else {
        format!("{}: ", super::source::clip(&key.to_string()))
    }
}

/// A value refused at a key path: what is wrong and what was expected, and the cause if another
/// check refused it. Keys are relative to the table the check saw; [`Invalid::within`] puts
/// them under their parent.
#[derive(Debug, thiserror::Error)]
#[error("{}{problem}", key_colon(.key))]
pub struct Invalid {
    /// Where, relative to the table checked.
    pub key: KeyPath,
    /// What is wrong and what was expected (quotes of the input clipped).
    pub problem: String,
    /// The check of another crate that refused it.
    #[source]
    pub cause: Option<Cause>,
}

impl Invalid {
    /// A refusal of the value at `key`.
    pub fn new(key: KeyPath, problem: impl Into<String>) -> Self {
        Self {
            key,
            problem: problem.into(),
            cause: None,
        }
    }

    /// A refusal of the value at the key path `key` written out (`"camera.width_px"`); a
    /// malformed path is kept whole as one key.
    pub fn at(key: &str, problem: impl Into<String>) -> Self {
        let key = key.parse().unwrap_or_else(|_| KeyPath::root().key(key));
        Self::new(key, problem)
    }

    /// The same refusal with the error that caused it.
    pub fn caused_by(mut self, cause: impl Into<Cause>) -> Self {
        self.cause = Some(cause.into());
        self
    }

    /// The same refusal with its key under `parent`.
    pub fn within(mut self, parent: &KeyPath) -> Self {
        self.key = parent.join(&self.key);
        self
    }
}

/// A configuration that cannot be used, located.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file itself cannot be used (missing, not a regular file, too large).
    #[error("{file}")]
    Read {
        /// The file as given (clipped).
        file: String,
        /// Why.
        #[source]
        source: ReadError,
    },
    /// A value, a syntax error or a type error at a place.
    #[error("{at}: {}{problem}", key_colon(.key))]
    At {
        /// Where it was written or given.
        at: Origin,
        /// The key path of the value (the document itself for a syntax error).
        key: KeyPath,
        /// What is wrong and what was expected.
        problem: String,
        /// The check of another crate that refused it.
        #[source]
        cause: Option<Cause>,
    },
}

impl ConfigError {
    /// A refusal located at `at`.
    pub fn at(at: Origin, invalid: Invalid) -> Self {
        ConfigError::At {
            at,
            key: invalid.key,
            problem: invalid.problem,
            cause: invalid.cause,
        }
    }

    /// Where the error is, when it has a place.
    pub fn origin(&self) -> Option<&Origin> {
        match self {
            ConfigError::At { at, .. } => Some(at),
            ConfigError::Read { .. } => None,
        }
    }

    /// The 1-based line of the error, when it is in a file.
    pub fn line(&self) -> Option<usize> {
        match self.origin() {
            Some(Origin::File { line, .. }) => Some(*line),
            _ => None,
        }
    }

    /// The key path refused (the document itself for syntax errors and unreadable files).
    pub fn key(&self) -> KeyPath {
        match self {
            ConfigError::At { key, .. } => key.clone(),
            ConfigError::Read { .. } => KeyPath::root(),
        }
    }

    /// Whether the spec's parser refused a key it does not have (an unknown field).
    pub fn is_unknown_key(&self) -> bool {
        matches!(self, ConfigError::At { problem, .. } if problem.starts_with("unknown field `"))
    }

    /// The refusal without its place: the key, what is wrong, the cause.
    pub fn into_invalid(self) -> Invalid {
        match self {
            ConfigError::At {
                key,
                problem,
                cause,
                ..
            } => Invalid {
                key,
                problem,
                cause,
            },
            ConfigError::Read { file, source } => {
                Invalid::new(KeyPath::root(), file).caused_by(source)
            }
        }
    }
}
