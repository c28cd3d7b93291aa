//! Embeds the operator page that `scripts/build-web.sh` builds into `web/dist` (every file
//! there, served at `/<name>`). When it has not been built, the server still builds and `/`
//! answers a page that says how to build it. Also puts the MuJoCo library directory into the
//! rpath of the tests and benches, as spots-cli's build script does (docs/mujoco.md).

use std::fmt::Write;
use std::path::Path;

fn main() {
    println!("cargo::rerun-if-env-changed=DEP_SPOTS_MUJOCO_LIB_DIR");
    if let Ok(dir) = std::env::var("DEP_SPOTS_MUJOCO_LIB_DIR") {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    }
    let dist = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../web/dist");
    println!("cargo::rerun-if-changed={}", dist.display());
    let mut files: Vec<_> = std::fs::read_dir(&dist)
        .map(|d| {
            d.filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| p.is_file())
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    let mut out = String::from("/// The page's files: (path, content type, bytes).\n");
    out.push_str("pub const ASSETS: &[(&str, &str, &[u8])] = &[\n");
    for p in &files {
        println!("cargo::rerun-if-changed={}", p.display());
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        let mime = match p.extension().and_then(|e| e.to_str()).unwrap_or_default() {
            "html" => "text/html; charset=utf-8",
            "js" => "text/javascript; charset=utf-8",
            "css" => "text/css; charset=utf-8",
            "png" => "image/png",
            "svg" => "image/svg+xml",
            "json" => "application/json",
            _ => "application/octet-stream",
        };
        let abs = p.canonicalize().unwrap_or_else(|_| p.clone());
        let _ = writeln!(
            out,
            "    (\"/{name}\", \"{mime}\", include_bytes!({:?})),",
            abs.display().to_string()
        );
    }
    out.push_str("];\n");
    if !files.iter().any(|p| p.ends_with("index.html")) {
        println!(
            "cargo::warning=web/dist is not built: the server's page will say so (bash scripts/build-web.sh builds it)"
        );
    }
    let target = Path::new(&std::env::var("OUT_DIR").unwrap_or_default()).join("web_assets.rs");
    if let Err(e) = std::fs::write(&target, out) {
        panic!("writing {}: {e}", target.display());
    }
}
