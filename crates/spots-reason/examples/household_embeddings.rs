//! Writes `assets/reasoning/household-questions.f32`: the built-in household prior's question
//! embeddings, so that a reasoner need not compute them before its first answer.
//!
//! ```text
//! cargo run -p spots-reason --release --example household_embeddings
//! ```
//! Run it after changing `assets/reasoning/household-votes.json` or the model; the test
//! `shipped_question_embeddings_match_the_model` says when it is due.

use std::path::PathBuf;
use std::process::ExitCode;

use spots_reason::{EmbeddedReasoner, Embedder, HouseholdPrior, ReasonError};

fn main() -> ExitCode {
    let out = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/reasoning/household-questions.f32");
    let run = || -> Result<usize, ReasonError> {
        let embedder = Embedder::from_default_location()?;
        let table = HouseholdPrior::builtin()?;
        let mut bytes = Vec::new();
        for o in table.objects() {
            for x in embedder.embed(&EmbeddedReasoner::prior_question(o))?.iter() {
                bytes.extend_from_slice(&x.to_le_bytes());
            }
        }
        spots_core::output::write_atomic(&out, &bytes).map_err(|e| ReasonError::Io {
            path: out.clone(),
            source: std::io::Error::other(e.to_string()),
        })?;
        Ok(table.objects().len())
    };
    match run() {
        Ok(n) => {
            println!("wrote {} ({n} questions)", out.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
