//! afl target `mesh_stl` (see fuzz/src/harness.rs).

fn main() {
    spots_fuzz::main_for("mesh_stl");
}
