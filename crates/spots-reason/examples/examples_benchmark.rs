//! The examples benchmark (docs/reasoning.md): held-out objects placed in rooms whose
//! receptacles hold examples, built from Housekeep's annotations with a seeded generator.
//!
//! ```text
//! cargo run -p spots-reason --release --example examples_benchmark [-- [PATH] [--seed N] [--per-half N]]
//! ```
//! Without a path it reads `../shared/datasets/housekeep-dev.json` relative to the repository.

use std::path::PathBuf;
use std::process::ExitCode;

use spots_reason::{EmbeddedReasoner, ReasonError, examples_benchmark};

fn main() -> ExitCode {
    let mut path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/datasets/housekeep-dev.json");
    let (mut seed, mut per_half) = (7u64, 50usize);
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut number = |name: &str| -> Option<u64> {
            let n = args.next().and_then(|n| n.parse().ok());
            if n.is_none() {
                eprintln!("error: {name} takes a whole number");
            }
            n
        };
        match a.as_str() {
            "--seed" => match number("--seed") {
                Some(n) => seed = n,
                None => return ExitCode::from(2),
            },
            "--per-half" => match number("--per-half") {
                Some(n) if (1..=1000).contains(&n) => per_half = n as usize,
                _ => {
                    eprintln!("error: --per-half takes 1 to 1000");
                    return ExitCode::from(2);
                }
            },
            _ => path = PathBuf::from(a),
        }
    }
    let run = || -> Result<(), ReasonError> {
        let text = std::fs::read_to_string(&path).map_err(|source| ReasonError::Io {
            path: path.clone(),
            source,
        })?;
        let reasoner = EmbeddedReasoner::new()?;
        let start = std::time::Instant::now();
        let report = examples_benchmark(
            &text,
            &path.display().to_string(),
            &reasoner,
            seed,
            per_half,
        )?;
        println!(
            "examples benchmark: {} scenarios, {} held-out objects, seed {seed}; chance {:.3}",
            report.scenarios, report.held_out, report.chance
        );
        println!("| answered by | accuracy | 2 receptacles | 3 | 4 | 5 |");
        println!("|---|---:|---:|---:|---:|---:|");
        for s in &report.scores {
            let by: Vec<String> = (2..=5)
                .map(|k| {
                    s.by_receptacles
                        .get(&k)
                        .map_or("-".into(), |a| format!("{a:.3}"))
                })
                .collect();
            println!("| {} | {:.3} | {} |", s.variant, s.accuracy, by.join(" | "));
        }
        println!("{:.1} s", start.elapsed().as_secs_f64());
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
