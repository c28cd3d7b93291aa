//! afl target `urdf` (see fuzz/src/harness.rs).

fn main() {
    spots_fuzz::main_for("urdf");
}
