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

/// Progress of a running call: the pipeline's events counted by the workers, read by the
/// waiting Python thread.
#[derive(Debug, Default)]
pub struct Progress {
    done: std::sync::atomic::AtomicUsize,
    total: std::sync::atomic::AtomicUsize,
}

impl Progress {
    /// Counts one pipeline event.
    pub fn event(&self, ev: spots_core::pipeline::ProgressEvent) {
        use spots_core::pipeline::ProgressEvent as E;
        use std::sync::atomic::Ordering::Relaxed;
        match ev {
            E::Candidates(n) => self.total.store(n, Relaxed),
            E::RolloutDone => {
                self.done.fetch_add(1, Relaxed);
            }
        }
    }

    fn read(&self) -> (usize, usize) {
        use std::sync::atomic::Ordering::Relaxed;
        (self.done.load(Relaxed), self.total.load(Relaxed))
    }
}

/// How often the waiting thread checks for Ctrl-C and reports progress.
const POLL: std::time::Duration = std::time::Duration::from_millis(20);

/// Runs `f` on a worker thread without the GIL while the calling thread, every 20 ms, checks
/// for signals (`KeyboardInterrupt`) and calls `progress(done, total)` when the rollout
/// count changed (and once more at the end). A signal's exception, or one raised by
/// `progress`, sets the cancel flag `f` was given (`VerifyOptions::cancel`, the same token
/// Rust callers use), waits for `f` to stop (within one rollout per worker) and is raised.
///
/// # Errors
/// The failure of `f`, or the exception of a signal or of `progress`.
pub fn interruptible<T: Send>(
    py: Python<'_>,
    progress: Option<Py<PyAny>>,
    f: impl FnOnce(&Progress, std::sync::Arc<std::sync::atomic::AtomicBool>) -> Result<T, Failure>
    + Send,
) -> PyResult<T> {
    use std::sync::atomic::{AtomicBool, Ordering};
    let cancel = std::sync::Arc::new(AtomicBool::new(false));
    let counts = Progress::default();
    let mut reported = (usize::MAX, usize::MAX);
    let mut report = |py: Python<'_>, now: (usize, usize)| -> PyResult<()> {
        match &progress {
            Some(cb) if now != reported && now.1 > 0 => {
                reported = now;
                cb.call1(py, now).map(drop)
            }
            _ => Ok(()),
        }
    };
    let (result, raised) = py.detach(|| {
        std::thread::scope(|s| {
            let worker = {
                let cancel = cancel.clone();
                let counts = &counts;
                s.spawn(move || guard(|| f(counts, cancel)))
            };
            let mut raised: Option<PyErr> = None;
            while !worker.is_finished() {
                std::thread::park_timeout(POLL);
                if raised.is_some() {
                    continue;
                }
                let now = counts.read();
                let r = Python::attach(|py| py.check_signals().and_then(|()| report(py, now)));
                if let Err(e) = r {
                    cancel.store(true, Ordering::SeqCst);
                    raised = Some(e);
                }
            }
            let result = worker.join().unwrap_or_else(|_| {
                Err(Failure::Runtime(
                    "internal error in spots (a bug, please report it): worker thread panicked"
                        .to_owned(),
                ))
            });
            (result, raised)
        })
    });
    if let Some(e) = raised {
        return Err(e);
    }
    let value = result.map_err(|e| e.into_pyerr(py))?;
    report(py, counts.read())?;
    Ok(value)
}
