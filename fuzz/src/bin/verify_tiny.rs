//! afl target `verify_tiny` (see fuzz/src/harness.rs).

fn main() {
    spots_fuzz::main_for("verify_tiny");
}
