//! `spots-cli`: stable, sensible placement poses from the command line.
//!
//! Exit codes: 0 success, 2 bad input (the message names the file and field), 1 runtime
//! failure, 3 no stable placement found (`verify` and `combine`: the run finished and its
//! outputs are written, but no candidate was stable), 130 interrupted (Ctrl-C or SIGTERM: the
//! run stops and leaves no partial output).

mod bench;
mod compare;
mod plot;
mod reason;
mod serve;
mod truth;
mod verify;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// SPOTS: Stable Placement of Objects with reasoning.
#[derive(Parser, Debug)]
#[command(name = "spots-cli", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Verify candidate placements of a scene and print the recommended poses.
    Verify(verify::VerifyArgs),
    /// Combine the partials of a sharded query (`verify --shard K/N --partial FILE`) into
    /// exactly the result `verify` gives: reasoning, density, samples and confirmations.
    Combine(verify::CombineArgs),
    /// Rank receptacles for one query or an array of them (no physics); prints JSON.
    Reason(reason::ReasonArgs),
    /// Draw a result file (`verify --json`) as a PNG: top and side views of the density.
    Plot(plot::PlotArgs),
    /// Run scenes through two physics backends (default rapier and mujoco) and print how
    /// often they agree on stable versus unstable, with every disagreement and its pose.
    Compare(compare::CompareArgs),
    /// The paper's benchmark (Table I): six randomized scenarios, SPOTS and baselines,
    /// every returned pose judged by an independent MuJoCo judge.
    Bench(bench::BenchArgs),
    /// The physics-truth suite: seeded scenes whose verdict follows from statics (ledges,
    /// overhangs, friction slopes, faceted and concave meshes, stacked supports, symmetric
    /// targets), run on every engine; accuracy, false accepts and rejects, agreement.
    Truth(truth::TruthArgs),
    /// The operator station: an HTTP API and a live 3D web page where an operator picks the
    /// pose a robot places its object at (docs/serve.md).
    Serve(serve::ServeArgs),
    /// Print the scene format's JSON Schema.
    Schema,
    /// Print the licences of this binary: SPOTS is Apache-2.0, and the works of others it
    /// carries, with theirs (NOTICE).
    Licenses,
    /// (debug) Write a scene's compiled MuJoCo model and its placed start poses, for
    /// `scripts/rollout_reference.py`.
    #[cfg(feature = "mujoco")]
    #[command(hide = true)]
    MujocoExport(compare::ExportArgs),
}

/// Exit code of `verify` and `combine` when the run finished but no candidate was stable.
pub const EXIT_NO_PLACEMENT: u8 = 3;

/// An error with its exit code: 2 for bad input, 1 for runtime failures.
#[derive(Debug)]
pub struct CliError {
    /// Exit code.
    pub code: u8,
    /// The error chain.
    pub error: anyhow::Error,
}

impl CliError {
    /// Bad input (exit 2).
    pub fn input(error: impl Into<anyhow::Error>) -> Self {
        Self {
            code: 2,
            error: error.into(),
        }
    }

    /// Runtime failure (exit 1).
    pub fn runtime(error: impl Into<anyhow::Error>) -> Self {
        Self {
            code: 1,
            error: error.into(),
        }
    }
}

impl From<spots_core::SpotsError> for CliError {
    fn from(e: spots_core::SpotsError) -> Self {
        let code = if e.is_bad_input() {
            2
        } else if matches!(e, spots_core::SpotsError::Cancelled) {
            130
        } else {
            1
        };
        Self {
            code,
            error: e.into(),
        }
    }
}

/// The worker pool for `--threads`: 0 is bad input, more than
/// [`spots_core::limits::MAX_THREADS`] are capped with a warning on stderr, none means all
/// cores.
///
/// # Errors
/// `--threads 0` (exit 2), or threads that cannot start (exit 1).
pub fn worker_pool(threads: Option<usize>) -> Result<rayon::ThreadPool, CliError> {
    if threads == Some(0) {
        return Err(CliError::input(anyhow::anyhow!(
            "--threads: must be at least 1"
        )));
    }
    let (n, capped) = spots_core::limits::thread_count(threads);
    if let Some(w) = capped {
        eprintln!("warning: --threads: {w}");
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .map_err(|e| CliError::runtime(anyhow::Error::new(e).context("starting worker threads")))
}

/// Temporary output files being written now: a second Ctrl-C removes them before it exits.
static PENDING: std::sync::Mutex<Vec<std::path::PathBuf>> = std::sync::Mutex::new(Vec::new());

/// Installs the Ctrl-C / SIGTERM handler and returns the flag it sets. The first signal
/// asks the run to stop (it does within one rollout per worker, and drops its temporary
/// outputs); a second removes any temporary output still being written and exits at once.
/// Both exit with code 130.
pub fn interrupt_flag() -> std::sync::Arc<std::sync::atomic::AtomicBool> {
    use std::sync::atomic::{AtomicBool, Ordering};
    let flag = std::sync::Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    let installed = ctrlc::set_handler(move || {
        if f.swap(true, Ordering::SeqCst) {
            if let Ok(p) = PENDING.lock() {
                for path in p.iter() {
                    let _ = std::fs::remove_file(path);
                }
            }
            std::process::exit(130);
        }
        eprintln!("interrupted: stopping (press Ctrl-C again to quit at once)");
    });
    if let Err(e) = installed {
        eprintln!("warning: cannot catch Ctrl-C ({e}); an interrupt may leave temporary files");
    }
    flag
}

/// Remembers (or, with `false`, forgets) a temporary output for the interrupt handler.
pub fn track_pending(path: &std::path::Path, pending: bool) {
    if let Ok(mut p) = PENDING.lock() {
        p.retain(|q| q != path);
        if pending {
            p.push(path.to_path_buf());
        }
    }
}

/// Writes to stdout; a closed pipe (e.g. `| head`) is not an error.
///
/// # Errors
/// Other write failures (exit 1).
pub fn print_out(text: &str) -> Result<(), CliError> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(CliError::runtime(
            anyhow::Error::new(e).context("writing to stdout"),
        )),
        _ => Ok(()),
    }
}

fn main() -> ExitCode {
    // Panics caught inside parry, the mesh readers and mujoco-rs become errors naming the
    // input; only those print nothing.
    spots_core::caught::install_quiet_hook();
    let cli = Cli::parse();
    let found = |r: Result<verify::Found, CliError>| {
        r.map(|f| match f {
            verify::Found::Placements => 0,
            verify::Found::Nothing => EXIT_NO_PLACEMENT,
        })
    };
    let done = |r: Result<(), CliError>| r.map(|()| 0u8);
    let r = match cli.command {
        Command::Verify(a) => found(verify::run(&a)),
        Command::Combine(a) => found(verify::combine(&a)),
        Command::Reason(a) => done(reason::run(&a)),
        Command::Plot(a) => done(plot::run(&a)),
        Command::Compare(a) => done(compare::run(&a)),
        Command::Bench(a) => done(bench::run(&a)),
        Command::Truth(a) => done(truth::run(&a)),
        Command::Serve(a) => done(serve::run(&a)),
        #[cfg(feature = "mujoco")]
        Command::MujocoExport(a) => done(compare::export(&a)),
        Command::Schema => done(print_out(&spots_core::schema::scene_schema_json())),
        Command::Licenses => done(print_out(spots_serve::NOTICE)),
    };
    match r {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("error: {:#}", e.error);
            ExitCode::from(e.code)
        }
    }
}
