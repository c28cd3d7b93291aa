//! Scores the embedded reasoner on Housekeep's annotations and prints the mAP.
//!
//! ```text
//! cargo run -p spots-reason --release --example housekeep [-- [PATH/TO/housekeep.json] [--folds N]]
//! ```
//! Without a path it reads `../shared/datasets/housekeep-dev.json` relative to the repository.
//!
//! It prints two figures: the reasoner without its household prior, and the reasoner with a
//! prior that has not seen the objects it ranks (`--folds N`, default 5: N-fold
//! cross-validation by object over the prior built from the same file). On a file of objects
//! the built-in prior has never seen (not housekeep-dev.json), `--folds 0` scores the
//! shipped reasoner as it is.

use std::path::PathBuf;
use std::process::ExitCode;

use spots_reason::{
    EmbeddedReasoner, HouseholdPrior, HousekeepOptions, HousekeepReport, housekeep_map,
    housekeep_map_folds,
};

fn main() -> ExitCode {
    let mut path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/datasets/housekeep-dev.json");
    let mut folds = 5usize;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--folds" {
            match args.next().and_then(|n| n.parse().ok()) {
                Some(n) if n != 1 => folds = n,
                _ => {
                    eprintln!(
                        "error: --folds takes 0 (no cross-validation) or a count of at least 2"
                    );
                    return ExitCode::from(2);
                }
            }
        } else {
            path = PathBuf::from(a);
        }
    }
    let print = |label: &str, report: &HousekeepReport| {
        println!(
            "housekeep mAP {:.3} over {} (object, room) pairs, {} objects, {label}, {:.1} s",
            report.map, report.pairs, report.objects, report.seconds
        );
    };
    let run = || -> Result<(), spots_reason::ReasonError> {
        let reasoner = EmbeddedReasoner::new()?;
        let plain = reasoner.with_household(None);
        let report = housekeep_map(&path, &plain)?;
        print("embedded, no household prior", &report);
        let report = if folds == 0 {
            housekeep_map(&path, &reasoner)?
        } else {
            // The prior comes from the scored file itself, each fold held out in turn.
            let text =
                std::fs::read_to_string(&path).map_err(|source| spots_reason::ReasonError::Io {
                    path: path.clone(),
                    source,
                })?;
            let own = reasoner.with_household(Some(housekeep_prior(&text, &path)?));
            housekeep_map_folds(&path, &own, folds, &HousekeepOptions::default())?
        };
        for (room, s) in &report.per_room {
            println!("{room:>16}  mAP {:.3}  ({} pairs)", s.map, s.pairs);
        }
        let label = if folds == 0 {
            "embedded with the built-in household prior".to_owned()
        } else {
            format!("embedded with a household prior, {folds}-fold cross-validation by object")
        };
        print(&label, &report);
        Ok(())
    };
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// A household prior built from a Housekeep annotation file (the same reduction as
/// scripts/make-household-prior.py: correct votes of 10 annotators).
fn housekeep_prior(
    text: &str,
    path: &std::path::Path,
) -> Result<HouseholdPrior, spots_reason::ReasonError> {
    HouseholdPrior::from_housekeep(text, &path.display().to_string())
}
