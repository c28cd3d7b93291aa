//! `reason`: rank the receptacles of reasoning queries, as `spots-reason` does.

use std::path::PathBuf;

use pyo3::prelude::*;
use spots_reason::scene::ReasonerKind;
use spots_reason::{LlmOptions, Ranking, Reasoner};

use crate::errors::{Failure, detached};

/// The reasoner names `reasoner=` accepts.
pub const REASONERS: &[&str] = &["embedded", "llm", "llm-strict", "none"];

/// Parses a reasoner name, naming the `reasoner` argument on error.
///
/// # Errors
/// An unknown name.
pub fn parse_kind(name: &str) -> Result<ReasonerKind, Failure> {
    ReasonerKind::parse(name).ok_or_else(|| {
        Failure::input(
            "reasoner",
            format!(
                "unknown reasoner {name:?}; expected one of: {}",
                REASONERS.join(", ")
            ),
        )
    })
}

/// The LLM limits of `llm_timeout=` and `llm_budget=` (seconds), naming the argument on
/// error.
///
/// # Errors
/// A value that is not above 0 and at most 3600 seconds.
pub fn llm_options((timeout, budget): (Option<f64>, Option<f64>)) -> Result<LlmOptions, Failure> {
    LlmOptions::from_secs(timeout, budget)
        .map_err(|(which, why)| Failure::input(["llm_timeout", "llm_budget"][which.min(1)], why))
}

fn reasoner_for(name: &str, llm: &LlmOptions) -> Result<Box<dyn Reasoner>, Failure> {
    let kind = parse_kind(name)?;
    spots_reason::scene::reasoner(kind, llm)?.ok_or_else(|| {
        Failure::input(
            "reasoner",
            "\"none\" ranks nothing; use \"embedded\" or \"llm\"",
        )
    })
}

/// Ranks every query of a query file's text (one query or an array of them), in order.
/// `origin` names the source in errors.
#[pyfunction]
#[pyo3(signature = (text, *, origin, reasoner="embedded", llm_timeout=None, llm_budget=None))]
pub fn reason_json(
    py: Python<'_>,
    text: String,
    origin: PathBuf,
    reasoner: &str,
    llm_timeout: Option<f64>,
    llm_budget: Option<f64>,
) -> PyResult<Vec<Py<PyAny>>> {
    let name = reasoner.to_owned();
    let llm = llm_options((llm_timeout, llm_budget)).map_err(|e| e.into_pyerr(py))?;
    let rankings: Vec<Ranking> = detached(py, move || {
        let queries = spots_reason::parse_queries(&text, &origin)?;
        let r = reasoner_for(&name, &llm)?;
        queries
            .iter()
            .map(|q| spots_reason::answer(r.as_ref(), q).map_err(Failure::from))
            .collect()
    })?;
    rankings
        .iter()
        .map(|r| {
            pythonize::pythonize(py, r)
                .map(Bound::unbind)
                .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))
        })
        .collect()
}

/// The reasoner names `reasoner=` accepts.
#[pyfunction]
pub fn reasoner_names() -> Vec<&'static str> {
    REASONERS.to_vec()
}

/// Sets (or with `None` clears) the model folder of the embedded reasoner for this process,
/// used when no `SPOTS_MODEL_DIR` is set: the `spots` package calls it at import with the
/// model package it found in its own environment (see `spots_reason::find_model_dir`).
#[pyfunction]
pub fn set_model_dir(path: Option<PathBuf>) {
    spots_reason::set_host_model_dir(path);
}

/// The folder the embedded reasoner loads its model from, as `spots_reason::find_model_dir`
/// finds it now.
///
/// # Errors
/// `spots.ReasonerError` listing every folder searched when the model is not found.
#[pyfunction]
pub fn model_dir(py: Python<'_>) -> PyResult<PathBuf> {
    spots_reason::find_model_dir(None).map_err(|e| Failure::from(e).into_pyerr(py))
}
