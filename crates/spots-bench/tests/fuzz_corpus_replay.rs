//! Corpus replay of the fuzz targets (issue #12, part 6): every file in
//! `fuzz/corpus/<target>/` (the seed corpus) and `fuzz/regressions/<target>/` (each crash,
//! hang or runaway input the fuzzer found, minimized) goes through the same harness function
//! as the afl target, and must not panic; errors are the expected outcome of most inputs.
//!
//! The harness is not duplicated: `fuzz/src/harness.rs` is included here with `#[path]`, the
//! same file that `fuzz/src/lib.rs` includes for the afl targets. It depends only on crates
//! spots-bench already has (spots-core, spots-physics, spots-reason, serde_json, tempfile,
//! rayon), so this test runs in the normal `cargo test` without building the fuzz workspace
//! or afl. The `mjcf` target runs when the build has the MuJoCo backend (as the workspace
//! test run does, through spots-cli's default features) and is skipped otherwise.
//!
//! Each input runs in a child process (this test binary, filtered to `replay_child`) with
//! the campaign's limits: 2 GiB of address space (`ulimit -v`) and 10 s, so that an abort,
//! an out-of-memory or a hang fails with the input's name.
//!
//! To see what each input comes to (which error, or how many rollouts), run one in the
//! child mode by hand: `SPOTS_FUZZ_DEBUG=1 SPOTS_FUZZ_REPLAY_TARGET=scene
//! SPOTS_FUZZ_REPLAY_FILE=fuzz/corpus/scene/category_shelf.json cargo test --release -p
//! spots-bench --test fuzz_corpus_replay -- --exact replay_child --nocapture`.

#[allow(missing_docs, clippy::unwrap_used)]
#[path = "../../../fuzz/src/harness.rs"]
mod harness;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Per-input limits, as in the fuzz campaign (afl-fuzz -t 10000 -m 2048): 10 s of wall time
/// and 2 GiB of address space.
const INPUT_LIMIT: Duration = Duration::from_secs(10);
const MEMORY_LIMIT_KIB: u64 = 2 * 1024 * 1024;

/// Set in the child process that replays one input: the target and the file.
const CHILD_TARGET: &str = "SPOTS_FUZZ_REPLAY_TARGET";
const CHILD_FILE: &str = "SPOTS_FUZZ_REPLAY_FILE";

fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz")
}

/// The regular files of `dir` (none when it does not exist), sorted; notes beside the inputs
/// (`*.txt`, `*.md`, dot files) are not inputs.
fn files(dir: &Path) -> Vec<PathBuf> {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut out: Vec<PathBuf> = rd
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.is_file())
        .filter(|p| {
            !p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with('.') || n.ends_with(".md") || n.ends_with(".txt"))
        })
        .collect();
    out.sort();
    out
}

/// Replays one input in a child process (this test binary again, running only
/// [`replay_child`]) under the campaign's limits, so that an abort, a runaway allocation or a
/// hang fails this input alone, with its name, instead of taking down the test run. Returns
/// what went wrong, if anything.
fn replay_in_child(target: &str, input: &Path) -> Option<String> {
    let exe = std::env::current_exe().expect("test binary path");
    // Output to a file, not a pipe: a child that fills a pipe nobody reads would look hung.
    let log = tempfile::tempfile().expect("replay log file");
    let mut child = std::process::Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v {MEMORY_LIMIT_KIB} && exec \"$0\" \"$@\""
        ))
        .arg(exe)
        .args([
            "--exact",
            "replay_child",
            "--nocapture",
            "--test-threads",
            "1",
        ])
        .env(CHILD_TARGET, target)
        .env(CHILD_FILE, input)
        .env("RUST_BACKTRACE", "0")
        .stdin(std::process::Stdio::null())
        .stdout(log.try_clone().expect("replay log file"))
        .stderr(log.try_clone().expect("replay log file"))
        .spawn()
        .expect("start the replay child");
    let t0 = Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().expect("wait for the replay child") {
            break Some(st);
        }
        if t0.elapsed() > INPUT_LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let said = || {
        use std::io::{Read, Seek};
        let mut log = &log;
        let mut text = String::new();
        let _ = log.rewind();
        let _ = log.read_to_string(&mut text);
        // The panic or allocation failure and the line after it (the message), else the end.
        let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
        let first = lines
            .iter()
            .position(|l| l.contains("panicked at") || l.contains("memory allocation of"));
        let shown = match first {
            Some(k) => &lines[k..(k + 2).min(lines.len())],
            None => &lines[lines.len().saturating_sub(4)..],
        };
        shown.join("\n    ")
    };
    match status {
        None => Some(format!(
            "{}: still running after {INPUT_LIMIT:?} (a hang)",
            input.display()
        )),
        Some(st) if st.success() => None,
        Some(st) => Some(format!("{}: {st}\n    {}", input.display(), said())),
    }
}

/// The child's side of [`replay_in_child`]: runs the input named in the environment
/// through its harness in this process (a panic fails this test; an abort kills the
/// process). Without that environment it does nothing.
#[test]
fn replay_child() {
    let (Some(target), Some(file)) = (std::env::var_os(CHILD_TARGET), std::env::var_os(CHILD_FILE))
    else {
        return;
    };
    let target = target.to_string_lossy();
    let f = harness::target(&target).expect("target is in harness::TARGETS");
    let data = std::fs::read(&file).expect("read fuzz input");
    let ctx = harness::Ctx::new();
    f(&ctx, &data);
}

/// Runs every corpus and regression input of `target` through its harness, each in a
/// child process, and names the inputs that panicked, aborted, ran out of memory or hung.
fn replay(target: &str) {
    assert!(
        harness::target(target).is_some(),
        "{target} is not in harness::TARGETS"
    );
    let corpus = files(&fuzz_dir().join("corpus").join(target));
    assert!(
        !corpus.is_empty(),
        "fuzz/corpus/{target}/ has no seed inputs"
    );
    let inputs: Vec<PathBuf> = corpus
        .into_iter()
        .chain(files(&fuzz_dir().join("regressions").join(target)))
        .collect();
    let failures: Vec<String> = inputs
        .iter()
        .filter_map(|p| replay_in_child(target, p))
        .collect();
    assert!(
        failures.is_empty(),
        "{target}: {} of {} inputs failed:\n{}",
        failures.len(),
        inputs.len(),
        failures.join("\n")
    );
}

#[test]
fn every_target_has_a_test() {
    let names: Vec<&str> = harness::TARGETS.iter().map(|(n, _)| *n).collect();
    assert_eq!(
        names,
        [
            "scene",
            "query",
            "mjcf",
            "urdf",
            "mesh_obj",
            "mesh_stl",
            "verify_tiny"
        ]
    );
}

#[test]
fn scene_corpus() {
    replay("scene");
}

#[test]
fn query_corpus() {
    replay("query");
}

#[test]
fn mjcf_corpus() {
    if spots_physics::backend_by_name("mujoco").is_none() {
        eprintln!("mjcf_corpus: this build has no MuJoCo backend; skipped");
        return;
    }
    replay("mjcf");
}

#[test]
fn urdf_corpus() {
    replay("urdf");
}

#[test]
fn mesh_obj_corpus() {
    replay("mesh_obj");
}

#[test]
fn mesh_stl_corpus() {
    replay("mesh_stl");
}

#[test]
fn verify_tiny_corpus() {
    replay("verify_tiny");
}
