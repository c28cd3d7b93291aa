//! With the `mujoco` feature, gives the compiled module `spots/_spots.abi3.so` one rpath for
//! `libmujoco.so.3.17.0`: `$ORIGIN/../mujoco`, the `mujoco` wheel installed beside `spots` in
//! the same site-packages, which `spots` declares as a dependency. One MuJoCo is then loaded
//! in the process, shared with `import mujoco`, wherever the two wheels are installed. No
//! path of the build machine goes into the module (the wheel must install anywhere);
//! `scripts/build-python.sh` checks the rpath after the manylinux repair.

fn main() {
    if std::env::var_os("CARGO_FEATURE_MUJOCO").is_none() {
        return;
    }
    println!("cargo::rustc-link-arg-cdylib=-Wl,-rpath,$ORIGIN/../mujoco");
}
