//! The knowledge base's error type: every failure names the folder, file,
//! item, statement or model it is about, and what is wrong.
//!
//! The one thing to know: an operation that returns an error has changed
//! nothing on disk or in memory (staged changes in particular are never
//! touched by a failed call).

use fleetkb_core::ids::{IdError, ItemRef};
use fleetkb_core::validate::Violation;
use std::path::PathBuf;

/// Why a knowledge base operation failed.
#[derive(Debug, thiserror::Error)]
pub enum KbError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{} is not a fleetkb knowledge base (no kb.toml); make one with `fleetkb agent init`", path.display())]
    NotAKb { path: PathBuf },
    #[error("{} already holds a knowledge base", path.display())]
    AlreadyExists { path: PathBuf },
    #[error("{}: {message}", path.display())]
    Config { path: PathBuf, message: String },
    #[error("{}: format version {found} is not supported (this fleetkb reads version {supported})", path.display())]
    Version {
        path: PathBuf,
        found: u32,
        supported: u32,
    },
    #[error("{}, line {line}, column {column}: {message}", path.display())]
    Corrupt {
        path: PathBuf,
        line: u64,
        column: u64,
        message: String,
    },
    #[error("{}: not a file the knowledge base knows ({why})", path.display())]
    UnexpectedFile { path: PathBuf, why: String },
    #[error("item {item} is not staged: {over} (the fleet's item limit)")]
    TooLarge {
        item: fleetkb_core::ids::ItemRef,
        over: fleetkb_core::limits::OverLimit,
    },
    #[error("item {item} is not valid: {}", violations.iter().map(|v| v.message.as_str()).collect::<Vec<_>>().join("; "))]
    InvalidItem {
        item: ItemRef,
        violations: Vec<Violation>,
    },
    #[error("statement {statement:?}, column {column}: {message}")]
    Statement {
        statement: String,
        column: usize,
        message: String,
    },
    #[error("query: {message}\n{query}")]
    Query { query: String, message: String },
    #[error("model {model}: refused, {contradiction}")]
    Contradiction {
        model: String,
        contradiction: Box<super::Contradiction>,
    },
    #[error(transparent)]
    Id(#[from] IdError),
    #[error("in-memory store: {0}")]
    Store(String),
}

impl KbError {
    pub(crate) fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> KbError {
        let path = path.into();
        move |source| KbError::Io { path, source }
    }
}

impl From<crate::fsio::FsError> for KbError {
    fn from(e: crate::fsio::FsError) -> Self {
        KbError::Io {
            path: e.path,
            source: e.source,
        }
    }
}

impl From<crate::fsio::BatchError> for KbError {
    fn from(e: crate::fsio::BatchError) -> Self {
        crate::fsio::FsError::from(e).into()
    }
}

impl From<oxigraph::store::StorageError> for KbError {
    fn from(e: oxigraph::store::StorageError) -> Self {
        KbError::Store(e.to_string())
    }
}
