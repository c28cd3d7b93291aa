//! Where the embedded reasoner finds its model: the folder an embedding program sets
//! ([`set_host_model_dir`], what the `spots` Python package does at import) comes after
//! `SPOTS_MODEL_DIR` and before the Python environments, and a folder that lacks a file is
//! an error naming it. One test function: the host folder is process-wide.

mod common;

use spots_reason::{
    Embedder, MODEL_DIR_ENV, ReasonError, find_model_dir, host_model_dir, set_host_model_dir,
};

#[test]
fn the_host_folder_is_used_and_checked() {
    if std::env::var_os(MODEL_DIR_ENV).is_some_and(|v| !v.is_empty()) {
        eprintln!("SKIPPED: {MODEL_DIR_ENV} is set and comes first");
        return;
    }
    // An empty folder set by the host is an error naming it, not a reason to look further.
    let empty = std::env::temp_dir().join(format!("spots-no-model-{}", std::process::id()));
    std::fs::create_dir_all(&empty).expect("temp dir");
    set_host_model_dir(Some(empty.clone()));
    assert_eq!(host_model_dir().as_deref(), Some(empty.as_path()));
    let err = find_model_dir(None).expect_err("the host folder has no model");
    assert!(
        matches!(&err, ReasonError::ModelMissing { searched } if searched.as_slice() == std::slice::from_ref(&empty)),
        "{err}"
    );
    assert!(err.to_string().contains("spots-no-model-"), "{err}");
    set_host_model_dir(None);
    assert_eq!(host_model_dir(), None);
    std::fs::remove_dir(&empty).ok();

    // Without it the search goes on to the Python environments (a checkout's .venv here).
    // (common::reasoner skips with a message on a machine without the model, fails under CI.)
    if common::reasoner().is_none() {
        return;
    }
    let found = find_model_dir(None).expect("the model, as the reasoner found it");
    set_host_model_dir(Some(found.clone()));
    assert_eq!(find_model_dir(None).expect("the host folder"), found);
    let embedder = Embedder::load(&find_model_dir(None).expect("found")).expect("loads");
    assert_eq!(embedder.dir(), found.as_path());
    set_host_model_dir(None);
}
