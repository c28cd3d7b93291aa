//! afl target `mesh_obj` (see fuzz/src/harness.rs).

fn main() {
    spots_fuzz::main_for("mesh_obj");
}
