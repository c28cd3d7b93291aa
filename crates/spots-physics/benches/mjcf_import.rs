//! MJCF import of a large world (#16 section 2): the time and peak memory of reading a world
//! and building it for simulation (`PreparedScene::with_backend` + `build_world`), with its
//! visual-only elements discarded (the default) against `mjcf.keep_visual: true` (the whole
//! file compiled), the baseline of the same run.
//!
//! The world is written into a temporary folder: a table and a dish rack of boxes, a
//! six-link arm on hinge joints with position actuators (so it is held, as the authors' UR5e
//! is: two compiles) whose links give their inertia explicitly (as robot descriptions do),
//! and visual-only meshes and textures of the size of the authors' kitchen (24 meshes of
//! 16,002 vertices, 384k in all, half on the table and half on the arm; four 1024²
//! procedural textures, 12 MiB).
//!
//! Peak memory is each variant's own: a child process (this binary again) imports the world
//! once and reports its peak resident set (`VmHWM`), median of three.
//!
//! `cargo bench -p spots-physics --features mujoco --bench mjcf_import`

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use criterion::Criterion;
use spots_core::physics::PhysicsBackend;
use spots_core::prepare::PreparedScene;
use spots_physics::MujocoBackend;

/// Environment variable that makes this binary import one scene and report, then exit.
const CHILD: &str = "SPOTS_BENCH_MJCF_IMPORT_CHILD";
/// Environment variable naming a folder to write the world into and keep.
const WORLD_DIR: &str = "SPOTS_BENCH_MJCF_WORLD_DIR";
/// Visual meshes and their resolution (rings × segments + 2 poles).
const MESHES: usize = 24;
const RINGS: usize = 100;
const SEGMENTS: usize = 160;

/// A UV sphere of radius `r` as OBJ text.
fn sphere_obj(r: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "v 0 0 {r}");
    for i in 1..=RINGS {
        let th = std::f64::consts::PI * i as f64 / (RINGS + 1) as f64;
        for k in 0..SEGMENTS {
            let ph = std::f64::consts::TAU * k as f64 / SEGMENTS as f64;
            let _ = writeln!(
                s,
                "v {:.6} {:.6} {:.6}",
                r * th.sin() * ph.cos(),
                r * th.sin() * ph.sin(),
                r * th.cos()
            );
        }
    }
    let _ = writeln!(s, "v 0 0 {}", -r);
    let ring = |i: usize, k: usize| 2 + (i - 1) * SEGMENTS + k % SEGMENTS;
    let last = 2 + RINGS * SEGMENTS;
    for k in 0..SEGMENTS {
        let _ = writeln!(s, "f 1 {} {}", ring(1, k), ring(1, k + 1));
        let _ = writeln!(s, "f {last} {} {}", ring(RINGS, k + 1), ring(RINGS, k));
    }
    for i in 1..RINGS {
        for k in 0..SEGMENTS {
            let (a, b, c, d) = (
                ring(i, k),
                ring(i, k + 1),
                ring(i + 1, k + 1),
                ring(i + 1, k),
            );
            let _ = writeln!(s, "f {a} {d} {c}\nf {a} {c} {b}");
        }
    }
    s
}

/// Writes the world and its scenes (`keep.json`, `strip.json`, `plain.json`) into `dir`.
fn write_world(dir: &Path) {
    std::fs::create_dir_all(dir.join("meshes")).expect("mesh dir");
    let mut assets = String::new();
    for t in 0..4 {
        let _ = writeln!(
            assets,
            "    <texture name=\"tex{t}\" type=\"2d\" builtin=\"checker\" width=\"1024\" \
             height=\"1024\" rgb1=\"1 1 1\" rgb2=\"0.{t} 0.2 0.3\"/>\n    <material \
             name=\"mat{t}\" texture=\"tex{t}\"/>"
        );
    }
    for m in 0..MESHES {
        let file = format!("meshes/visual_{m}.obj");
        std::fs::write(dir.join(&file), sphere_obj(0.04 + 0.001 * m as f64)).expect("mesh");
        let _ = writeln!(assets, "    <mesh name=\"visual_{m}\" file=\"{file}\"/>");
    }
    let visual = |m: usize, pos: &str| {
        format!(
            "<geom type=\"mesh\" mesh=\"visual_{m}\" pos=\"{pos}\" contype=\"0\" \
             conaffinity=\"0\" material=\"mat{}\"/>",
            m % 4
        )
    };
    let mut world = String::new();
    world
        .push_str("    <light pos=\"0 0 3\"/>\n    <camera name=\"overview\" pos=\"0 -2 1.5\"/>\n");
    world
        .push_str("    <geom name=\"floor\" type=\"plane\" size=\"2 2 0.1\" material=\"mat0\"/>\n");
    world.push_str("    <body name=\"table\" pos=\"0 0 0.38\">\n      <geom type=\"box\" size=\"0.6 0.4 0.02\"/>\n");
    for m in 0..12 {
        let _ = writeln!(
            world,
            "      {}",
            visual(m, &format!("{} 0.3 0.1", -0.5 + 0.09 * m as f64))
        );
    }
    world.push_str("    </body>\n    <body name=\"rack\" pos=\"0.3 -0.1 0.4\">\n");
    for k in 0..8 {
        let _ = writeln!(
            world,
            "      <geom type=\"box\" size=\"0.003 0.1 0.04\" pos=\"{} 0 0.04\"/>",
            -0.08 + 0.02 * f64::from(k)
        );
    }
    world.push_str("    </body>\n    <body name=\"base\" pos=\"-0.4 -0.25 0.4\">\n      <geom type=\"cylinder\" size=\"0.06 0.05\" pos=\"0 0 0.05\"/>\n");
    let mut close = String::new();
    let mut actuators = String::new();
    for l in 0..6 {
        let axis = if l % 2 == 0 { "0 0 1" } else { "0 1 0" };
        let _ = writeln!(
            world,
            "      <body name=\"link{l}\" pos=\"0 0 0.1\">\n        <joint name=\"j{l}\" \
             type=\"hinge\" axis=\"{axis}\" range=\"-3 3\"/>\n        <inertial \
             pos=\"0 0 0.05\" mass=\"1.2\" diaginertia=\"0.004 0.004 0.002\"/>\n        \
             <geom type=\"capsule\" size=\"0.03 0.04\" pos=\"0 0 0.05\"/>\n        {}",
            visual(12 + 2 * l, "0 0 0.02")
        );
        let _ = writeln!(world, "        {}", visual(13 + 2 * l, "0 0 0.08"));
        close.push_str("      </body>\n");
        let _ = writeln!(actuators, "    <position joint=\"j{l}\" kp=\"100\"/>");
    }
    world.push_str(&close);
    world.push_str("    </body>\n");
    let xml = format!(
        "<mujoco model=\"large world\">\n  <asset>\n{assets}  </asset>\n  <worldbody>\n{world}  \
         </worldbody>\n  <actuator>\n{actuators}  </actuator>\n</mujoco>\n"
    );
    std::fs::write(dir.join("world.xml"), xml).expect("world");
    // plain.json leaves `keep_visual` out (its default, false), for builds that predate it.
    for (name, mjcf) in [
        ("keep.json", ", \"keep_visual\": true"),
        ("strip.json", ", \"keep_visual\": false"),
        ("plain.json", ""),
    ] {
        let scene = format!(
            "{{\"version\": 1, \"mjcf\": {{\"file\": \"world.xml\"{mjcf}}}, \
             \"target\": {{\"name\": \"block\", \"label\": \"block\", \"geometry\": \
             {{\"type\": \"box\", \"size\": [0.05, 0.05, 0.05]}}, \"density\": 500.0, \
             \"orientations\": [{{\"name\": \"flat\"}}]}}, \"candidates\": {{\"on\": \
             [\"table\"], \"spacing\": 0.1}}, \"params\": {{\"seed\": 0}}}}"
        );
        std::fs::write(dir.join(name), scene).expect("scene");
    }
}

/// Reads the world and builds it for simulation, as a query does.
fn import(scene: &Path) {
    let src = spots_core::load_scene(scene).expect("scene loads");
    let prepared = PreparedScene::with_backend(&src, &MujocoBackend).expect("prepares");
    let world = MujocoBackend.build_world(&prepared).expect("builds");
    std::hint::black_box(world.timestep());
}

/// The peak resident set of this process, KiB.
fn peak_kib() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap_or(0)
}

/// Median (seconds, peak MiB) of three child processes importing `scene`.
fn measure_in_child(scene: &Path) -> (f64, f64) {
    let exe = std::env::current_exe().expect("this benchmark's path");
    let mut runs: Vec<(f64, f64)> = (0..3)
        .map(|_| {
            let out = Command::new(&exe)
                .env(CHILD, scene)
                .output()
                .expect("child runs");
            let text = String::from_utf8_lossy(&out.stdout);
            let mut it = text.split_whitespace();
            let secs: f64 = it.next().and_then(|v| v.parse().ok()).expect("seconds");
            let kib: f64 = it.next().and_then(|v| v.parse().ok()).expect("peak");
            (secs, kib / 1024.0)
        })
        .collect();
    runs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let time = runs[1].0;
    runs.sort_by(|a, b| a.1.total_cmp(&b.1));
    (time, runs[1].1)
}

fn main() {
    if let Some(scene) = std::env::var_os(CHILD) {
        let start = Instant::now();
        import(Path::new(&scene));
        println!("{} {}", start.elapsed().as_secs_f64(), peak_kib());
        return;
    }
    let tmp = tempfile::tempdir().expect("temp dir");
    // SPOTS_BENCH_MJCF_WORLD_DIR: write the world there and keep it (to time other builds,
    // e.g. `spots-cli verify DIR/strip.json --backend mujoco`, on the same files).
    let dir = std::env::var_os(WORLD_DIR).map_or_else(|| tmp.path().to_path_buf(), PathBuf::from);
    write_world(&dir);
    let scenes: [(&str, PathBuf); 2] = [
        ("keep_visual_baseline", dir.join("keep.json")),
        ("stripped", dir.join("strip.json")),
    ];
    let figures: Vec<(f64, f64)> = scenes.iter().map(|(_, s)| measure_in_child(s)).collect();
    for ((name, _), (t, m)) in scenes.iter().zip(&figures) {
        println!("mjcf_import/{name}: {t:.3} s, peak {m:.1} MiB (one process, median of 3)");
    }
    println!(
        "mjcf_import ratio stripped / keep_visual: time {:.3}, peak memory {:.3}",
        figures[1].0 / figures[0].0,
        figures[1].1 / figures[0].1
    );
    let mut c = Criterion::default().configure_from_args();
    {
        let mut g = c.benchmark_group("mjcf_import");
        g.sample_size(10);
        for (name, scene) in &scenes {
            g.bench_function(*name, |b| b.iter(|| import(scene)));
        }
        g.finish();
    }
    c.final_summary();
}
