//! Puts the MuJoCo library directory into the rpath of the fuzz targets, so they run under
//! afl without `LD_LIBRARY_PATH` (as crates/spots-bench/build.rs does for its tests).
//! spots-physics exports the directory as `DEP_SPOTS_MUJOCO_LIB_DIR` when its `mujoco`
//! feature is on.

fn main() {
    println!("cargo::rerun-if-env-changed=DEP_SPOTS_MUJOCO_LIB_DIR");
    if let Ok(dir) = std::env::var("DEP_SPOTS_MUJOCO_LIB_DIR") {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    }
}
