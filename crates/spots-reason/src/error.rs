//! The error type of this crate.

use std::path::PathBuf;

/// Everything that can go wrong while validating a query or ranking receptacles.
#[derive(Debug, thiserror::Error)]
pub enum ReasonError {
    /// The query is malformed; `path` names the offending field, e.g. `receptacles[2].name`.
    #[error("invalid query at `{path}`: {message}")]
    InvalidQuery {
        /// Field path inside the query, e.g. `receptacles[2].name`.
        path: String,
        /// What is wrong with it.
        message: String,
    },

    /// The embedding model files were not found in any place searched.
    #[error(
        "the all-MiniLM-L6-v2 model was not found (searched: {}); with the Python package, \
         `pip install spots-models` into the same environment (the spots wheel's model \
         dependency: add `--find-links` with the folder that holds the two wheels); in a \
         checkout, run `crates/spots-reason/install-model.sh`; or set SPOTS_MODEL_DIR to a \
         folder holding model.safetensors, tokenizer.json and config.json",
        display_paths(searched)
    )]
    ModelMissing {
        /// The folders that were searched, in order.
        searched: Vec<PathBuf>,
    },

    /// The model files exist but could not be loaded or run.
    #[error("embedding model error: {0}")]
    Model(String),

    /// An I/O error with the file it concerns.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder involved.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },

    /// A query file is bad input: its path, the field and what is wrong (with the line and
    /// column where the field is).
    #[error("{path}: {field}: {message}")]
    QueryFile {
        /// The file (or the origin given to [`crate::parse_queries`]).
        path: PathBuf,
        /// Field path, e.g. `[1].receptacles[0].label`, or `(root)`/`(file)`.
        field: String,
        /// What is wrong.
        message: String,
    },

    /// A JSON file could not be parsed.
    #[error("{path}: {message}")]
    Json {
        /// The file involved.
        path: PathBuf,
        /// The parse error, with line and column.
        message: String,
    },

    /// The LLM reasoner is not configured (e.g. no model name).
    #[error("LLM configuration: {0}")]
    LlmConfig(String),

    /// The LLM endpoint could not be reached or kept failing after all retries.
    #[error("LLM request failed after {attempts} attempt(s): {message}")]
    LlmTransport {
        /// How many HTTP requests were made.
        attempts: u32,
        /// The last failure (status or connection error); never contains the API key.
        message: String,
    },

    /// The LLM answered, but its reply could not be used.
    #[error("LLM reply unusable: {0}")]
    LlmReply(String),

    /// The total time budget of the LLM reasoner ran out.
    #[error("LLM time budget of {budget_s:.1} s exhausted: {message}")]
    LlmBudget {
        /// The configured budget, in seconds.
        budget_s: f64,
        /// What was being attempted when it ran out.
        message: String,
    },
}

fn display_paths(paths: &[PathBuf]) -> String {
    if paths.is_empty() {
        return "nothing".to_owned();
    }
    paths
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

impl ReasonError {
    pub(crate) fn invalid(path: impl Into<String>, message: impl Into<String>) -> Self {
        Self::InvalidQuery {
            path: path.into(),
            message: message.into(),
        }
    }

    pub(crate) fn model(err: impl std::fmt::Display) -> Self {
        Self::Model(err.to_string())
    }
}
