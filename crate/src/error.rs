//! The one error type of the crate: every failure is a value with a readable message
//! (DESIGN.md, "Errors are values"). In wasm it becomes a JS exception with the same text.

use std::fmt;

/// What went wrong, by kind, with a message a user can act on.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Error {
    /// The input bytes could not be read as the format they claim to be.
    Import(String),
    /// The mesh is readable but unusable (no triangles, non-finite coordinates, ...).
    InvalidMesh(String),
    /// The input has more triangles than the configured limit.
    TooLarge {
        /// Triangles found in the input.
        triangles: usize,
        /// The configured limit.
        limit: usize,
    },
    /// An option has a value outside its range.
    InvalidOption(String),
    /// Writing an output format failed.
    Export(String),
    /// The network could not run: bad or mismatched weights, no such backend, unusable
    /// inputs (TopGen Section 4).
    Model(String),
    /// The caller cancelled the run.
    Cancelled,
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Import(m) => write!(f, "cannot import: {m}"),
            Error::InvalidMesh(m) => write!(f, "invalid mesh: {m}"),
            Error::TooLarge { triangles, limit } => write!(
                f,
                "mesh too large: {triangles} triangles, the limit is {limit} (raise it with the max-triangles option)"
            ),
            Error::InvalidOption(m) => write!(f, "invalid option: {m}"),
            Error::Export(m) => write!(f, "cannot export: {m}"),
            Error::Model(m) => write!(f, "model: {m}"),
            Error::Cancelled => write!(f, "cancelled"),
        }
    }
}

impl std::error::Error for Error {}

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, Error>;
