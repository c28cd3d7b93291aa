//! SPOTS fuzz targets: the shared harness (also included by the corpus-replay test in
//! crates/spots-bench/tests/fuzz_corpus_replay.rs) and a `main` for afl.

use std::panic::AssertUnwindSafe;

#[path = "harness.rs"]
pub mod harness;

/// Runs target `name` under afl's persistent loop (the body of every `src/bin/*.rs`).
///
/// `fuzz_nohook!`: a panic that the code under test catches itself (spots-core catches
/// parry's VHACD panics and reports the mesh as an error) is handled input, not a crash; a
/// panic that escapes the harness still aborts, which afl records as a crash.
///
/// # Panics
/// On an unknown target name (a bug in the bin file).
pub fn main_for(name: &str) {
    let f = harness::target(name).expect("known fuzz target");
    // The context (its worker pool) is not unwind safe; a panic that reaches afl's loop
    // aborts the process anyway, so nothing observes it broken.
    let ctx = AssertUnwindSafe(harness::Ctx::new());
    afl::fuzz_nohook!(|data: &[u8]| {
        f(unwrap(&ctx), data);
    });
}

/// Through a function, so that the closure captures the whole wrapper, not its field.
fn unwrap(c: &AssertUnwindSafe<harness::Ctx>) -> &harness::Ctx {
    &c.0
}
