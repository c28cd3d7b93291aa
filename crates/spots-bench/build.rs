//! Puts the MuJoCo library directory into the rpath of spots-bench's tests, so they
//! run without `LD_RUN_PATH`/`LD_LIBRARY_PATH` (the linker does not pass rpaths on to
//! dependents). spots-physics's build script finds the directory and exports it as
//! `DEP_SPOTS_MUJOCO_LIB_DIR` when its `mujoco` feature is on; see docs/mujoco.md.

fn main() {
    println!("cargo::rerun-if-env-changed=DEP_SPOTS_MUJOCO_LIB_DIR");
    if let Ok(dir) = std::env::var("DEP_SPOTS_MUJOCO_LIB_DIR") {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    }
}
