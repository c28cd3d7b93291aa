//! afl target `scene` (see fuzz/src/harness.rs).

fn main() {
    spots_fuzz::main_for("scene");
}
