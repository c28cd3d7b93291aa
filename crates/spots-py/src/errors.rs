//! Errors at the Python boundary: typed failures that cross `py.detach` (they are `Send`),
//! turned into the exception classes of `spots.errors` once the GIL is held again.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A failure of a call, before it becomes a Python exception.
#[derive(Debug, Clone, PartialEq)]
pub enum Failure {
    /// Bad input (`spots.SceneError`, also a `ValueError`): names the file and the field.
    Scene {
        /// The scene file, when the scene came from one.
        file: Option<PathBuf>,
        /// The offending field, e.g. `objects[2].geometry.size`, or an argument name.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// The physics backend failed (`spots.BackendError`).
    Backend(String),
    /// The reasoner failed (`spots.ReasonerError`).
    Reasoner(String),
    /// Any other runtime failure (`spots.SpotsError`).
    Runtime(String),
}

impl Failure {
    /// Bad input for `field`.
    pub fn input(field: impl Into<String>, message: impl Into<String>) -> Self {
        Failure::Scene {
            file: None,
            field: field.into(),
            message: message.into(),
        }
    }

    /// The exception for this failure (a class of `spots.errors`, or a builtin fallback
    /// when the module cannot be imported).
    pub fn into_pyerr(self, py: Python<'_>) -> PyErr {
        match self.make(py) {
            Ok(e) => e,
            Err(e) => e,
        }
    }

    fn make(self, py: Python<'_>) -> PyResult<PyErr> {
        let errors = py.import("spots.errors");
        let (class, message, kwargs) = match self {
            Failure::Scene {
                file,
                field,
                message,
            } => {
                let kw = PyDict::new(py);
                kw.set_item("field", &field)?;
                kw.set_item("file", file.as_ref().map(|f| f.display().to_string()))?;
                ("SceneError", message, Some(kw))
            }
            Failure::Backend(m) => ("BackendError", m, None),
            Failure::Reasoner(m) => ("ReasonerError", m, None),
            Failure::Runtime(m) => ("SpotsError", m, None),
        };
        let Ok(errors) = errors else {
            // Only when `_spots` is imported without its package.
            return Ok(if class == "SceneError" {
                PyValueError::new_err(message)
            } else {
                PyRuntimeError::new_err(message)
            });
        };
        let cls = errors.getattr(class)?;
        let value = cls.call((message,), kwargs.as_ref())?;
        Ok(PyErr::from_value(value))
    }
}

impl From<spots_core::SceneError> for Failure {
    fn from(e: spots_core::SceneError) -> Self {
        Failure::Scene {
            file: e.file,
            field: e.field,
            message: e.message,
        }
    }
}

impl From<spots_core::SpotsError> for Failure {
    fn from(e: spots_core::SpotsError) -> Self {
        use spots_core::SpotsError as E;
        match e {
            E::Scene(s) => s.into(),
            E::Backend(b) => Failure::Backend(b.to_string()),
            E::Reasoner(m) => Failure::Reasoner(m),
            other => Failure::Runtime(other.to_string()),
        }
    }
}

impl From<spots_reason::ReasonError> for Failure {
    fn from(e: spots_reason::ReasonError) -> Self {
        use spots_reason::ReasonError as E;
        match e {
            E::InvalidQuery { path, message } => Failure::input(path, message),
            E::Json { path, message } => Failure::Scene {
                file: Some(path),
                field: "(root)".to_owned(),
                message,
            },
            E::QueryFile {
                path,
                field,
                message,
            } => Failure::Scene {
                file: Some(path),
                field,
                message,
            },
            E::Io { path, source } => Failure::Scene {
                file: Some(path),
                field: "(file)".to_owned(),
                message: format!("cannot read: {source}"),
            },
            other => Failure::Reasoner(other.to_string()),
        }
    }
}

/// Runs `f`, turning a panic into [`Failure::Runtime`] so that no Rust panic crosses into
/// Python. A panic is a bug in SPOTS; the message says so.
///
/// # Errors
/// Whatever `f` returns, or the panic as a failure.
pub fn guard<T>(f: impl FnOnce() -> Result<T, Failure>) -> Result<T, Failure> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_owned());
            Err(Failure::Runtime(format!(
                "internal error in spots (a bug, please report it): {what}"
            )))
        }
    }
}

/// Runs `f` without the GIL, guarded against panics, and raises its failure as the
/// matching `spots` exception.
///
/// # Errors
/// The failure of `f` as a Python exception.
pub fn detached<T: Send>(
    py: Python<'_>,
    f: impl FnOnce() -> Result<T, Failure> + Send,
) -> PyResult<T> {
    py.detach(|| guard(f)).map_err(|e| e.into_pyerr(py))
}
