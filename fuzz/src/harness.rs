//! The fuzz harness: one function per fuzz target, each taking the raw input bytes.
//!
//! This file is shared by two builds, on purpose, so that there is one harness:
//!
//! * the afl targets in `fuzz/src/bin/*.rs` (the `spots-fuzz` crate, its own cargo workspace,
//!   built with `cargo afl build`), through `fuzz/src/lib.rs`;
//! * the corpus-replay test `crates/spots-bench/tests/fuzz_corpus_replay.rs`, which includes it
//!   with `#[path = "../../../fuzz/src/harness.rs"] mod harness;` and runs every file in
//!   `fuzz/corpus/<target>/` and `fuzz/regressions/<target>/` through it in the normal
//!   `cargo test` run, without building the fuzz workspace or afl.
//!
//! So it may use only what both have: `spots-core`, `spots-physics`, `spots-reason`,
//! `serde_json`, `tempfile` and `rayon` (all dependencies of spots-bench), and no `afl`.
//! Errors are the expected outcome of most inputs and are ignored; a panic, an abort, a hang
//! (10 s per input) or memory past 2 GB is a finding.
//!
//! Files named by the input (mesh paths inside URDF and MJCF, included MJCF files) resolve in
//! a private temporary directory holding copies of the shipped fixtures, see [`Ctx`].

#![allow(dead_code)]

use std::path::{Path, PathBuf};

use serde_json::{Value, json};

/// A fuzz target: its name (the folder under `fuzz/corpus/`) and its harness function.
pub type Target = fn(&Ctx, &[u8]);

/// Every target, by the name of its corpus folder and afl binary.
pub const TARGETS: &[(&str, Target)] = &[
    ("scene", scene),
    ("query", query),
    ("mjcf", mjcf),
    ("urdf", urdf),
    ("mesh_obj", mesh_obj),
    ("mesh_stl", mesh_stl),
    ("verify_tiny", verify_tiny),
];

/// The harness function of a target by name.
pub fn target(name: &str) -> Option<Target> {
    TARGETS.iter().find(|(n, _)| *n == name).map(|(_, f)| *f)
}

/// Shipped files that inputs may refer to: the MJCF parts and meshes (as in `assets/mjcf/`),
/// the plate mesh, and a small cube as OBJ, STL and URDF.
const FIXTURES: &[(&str, &[u8])] = &[
    (
        "parts/shelf.xml",
        include_bytes!("../../assets/mjcf/parts/shelf.xml"),
    ),
    (
        "parts/mug_assets.xml",
        include_bytes!("../../assets/mjcf/parts/mug_assets.xml"),
    ),
    (
        "parts/arm.xml",
        include_bytes!("../../assets/mjcf/parts/arm.xml"),
    ),
    (
        "shelf_world.xml",
        include_bytes!("../../assets/mjcf/shelf_world.xml"),
    ),
    (
        "meshes/mug_base.obj",
        include_bytes!("../../assets/mjcf/meshes/mug_base.obj"),
    ),
    (
        "meshes/mug_handle.obj",
        include_bytes!("../../assets/mjcf/meshes/mug_handle.obj"),
    ),
    (
        "meshes/mug_wall_00.obj",
        include_bytes!("../../assets/mjcf/meshes/mug_wall_00.obj"),
    ),
    (
        "meshes/mug_wall_01.obj",
        include_bytes!("../../assets/mjcf/meshes/mug_wall_01.obj"),
    ),
    (
        "meshes/mug_wall_02.obj",
        include_bytes!("../../assets/mjcf/meshes/mug_wall_02.obj"),
    ),
    (
        "meshes/mug_wall_03.obj",
        include_bytes!("../../assets/mjcf/meshes/mug_wall_03.obj"),
    ),
    (
        "meshes/mug_wall_04.obj",
        include_bytes!("../../assets/mjcf/meshes/mug_wall_04.obj"),
    ),
    (
        "meshes/mug_wall_05.obj",
        include_bytes!("../../assets/mjcf/meshes/mug_wall_05.obj"),
    ),
    (
        "meshes/mug_wall_06.obj",
        include_bytes!("../../assets/mjcf/meshes/mug_wall_06.obj"),
    ),
    (
        "meshes/mug_wall_07.obj",
        include_bytes!("../../assets/mjcf/meshes/mug_wall_07.obj"),
    ),
    (
        "meshes/mug_wall_08.obj",
        include_bytes!("../../assets/mjcf/meshes/mug_wall_08.obj"),
    ),
    (
        "meshes/mug_wall_09.obj",
        include_bytes!("../../assets/mjcf/meshes/mug_wall_09.obj"),
    ),
    (
        "meshes/mug_wall_10.obj",
        include_bytes!("../../assets/mjcf/meshes/mug_wall_10.obj"),
    ),
    (
        "meshes/mug_wall_11.obj",
        include_bytes!("../../assets/mjcf/meshes/mug_wall_11.obj"),
    ),
    // arm_world.xml's visual meshes, which the repository lacks (as in the MuJoCo tests).
    ("arm_meshes/shoulder_visual.obj", TETRA_OBJ.as_bytes()),
    ("arm_meshes/upperarm_visual.obj", TETRA_OBJ.as_bytes()),
    ("arm_meshes/forearm_visual.obj", TETRA_OBJ.as_bytes()),
    // An included part with a body name that is not UTF-8 (Latin-1 "é"), for the regression
    // input that includes it: the fuzzer cannot put such bytes in a fixture.
    (
        "parts/latin1.xml",
        b"<mujoco><worldbody><body name=\"caf\xe9\"><geom size=\"0.1\"/></body></worldbody></mujoco>",
    ),
    // The scene target resolves in `assets/scenes/`, so that the shipped scenes' files exist:
    // "../meshes/plate.obj" (assets/scenes/), "../../assets/meshes/plate.obj" (tests/scenes/)
    // and "shelf_world.xml" (assets/mjcf/).
    (
        "assets/meshes/plate.obj",
        include_bytes!("../../assets/meshes/plate.obj"),
    ),
    (
        "assets/scenes/shelf_world.xml",
        include_bytes!("../../assets/mjcf/shelf_world.xml"),
    ),
    ("assets/scenes/cube.obj", CUBE_OBJ.as_bytes()),
    ("assets/scenes/cube.stl", CUBE_STL.as_bytes()),
    ("assets/scenes/cube.urdf", CUBE_URDF.as_bytes()),
    (
        "meshes/plate.obj",
        include_bytes!("../../assets/meshes/plate.obj"),
    ),
    ("cube.obj", CUBE_OBJ.as_bytes()),
    ("cube.stl", CUBE_STL.as_bytes()),
    ("meshes/cube.obj", CUBE_OBJ.as_bytes()),
    ("meshes/cube.stl", CUBE_STL.as_bytes()),
    ("cube.urdf", CUBE_URDF.as_bytes()),
];

const CUBE_OBJ: &str = "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0.1 0.1 0\n\
v 0 0 0.1\nv 0.1 0 0.1\nv 0 0.1 0.1\nv 0.1 0.1 0.1\n\
f 1 3 4\nf 1 4 2\nf 5 6 8\nf 5 8 7\nf 1 2 6\nf 1 6 5\n\
f 3 7 8\nf 3 8 4\nf 1 5 7\nf 1 7 3\nf 2 4 8\nf 2 8 6\n";

const TETRA_OBJ: &str = "v 0 0 0\nv 0.01 0 0\nv 0 0.01 0\nv 0 0 0.01\n\
f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";

const CUBE_STL: &str = "solid t\n\
facet normal 0 0 -1\n outer loop\n vertex 0 0 0\n vertex 0 1 0\n vertex 1 0 0\n endloop\n endfacet\n\
facet normal 0 -1 0\n outer loop\n vertex 0 0 0\n vertex 1 0 0\n vertex 0 0 1\n endloop\n endfacet\n\
facet normal -1 0 0\n outer loop\n vertex 0 0 0\n vertex 0 0 1\n vertex 0 1 0\n endloop\n endfacet\n\
facet normal 1 1 1\n outer loop\n vertex 1 0 0\n vertex 0 1 0\n vertex 0 0 1\n endloop\n endfacet\n\
endsolid t\n";

const CUBE_URDF: &str = r#"<robot name="cube"><link name="a"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link></robot>"#;

/// The fuzz context: a private temporary directory with the fixtures, where each input is
/// written when the code under test needs a file, and a one-thread worker pool (so that one
/// exec is one core, as afl assumes).
///
/// The directory is removed when the context is dropped in the process that made it. afl's
/// fork server makes it once and forks a child per batch of inputs; a child leaves it alone,
/// so the next child still finds it.
pub struct Ctx {
    dir: Option<tempfile::TempDir>,
    path: PathBuf,
    owner: u32,
    /// Made on first use: afl forks after [`Ctx::new`], and threads do not survive a fork.
    pool: std::sync::OnceLock<rayon::ThreadPool>,
}

impl Ctx {
    /// Makes the directory and writes the fixtures.
    ///
    /// # Panics
    /// When the temporary directory cannot be made (the harness cannot run at all).
    pub fn new() -> Self {
        let dir = tempfile::Builder::new()
            .prefix("spots-fuzz-")
            .tempdir()
            .expect("fuzz: temporary directory");
        for (name, text) in FIXTURES {
            let p = dir.path().join(name);
            if let Some(parent) = p.parent() {
                std::fs::create_dir_all(parent).expect("fuzz: fixture directory");
            }
            std::fs::write(&p, text).expect("fuzz: fixture");
        }
        Self {
            path: dir.path().to_path_buf(),
            dir: Some(dir),
            owner: std::process::id(),
            pool: std::sync::OnceLock::new(),
        }
    }

    /// The directory that relative paths resolve in.
    pub fn dir(&self) -> &Path {
        &self.path
    }

    fn pool(&self) -> &rayon::ThreadPool {
        self.pool.get_or_init(|| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .build()
                .expect("fuzz: worker pool")
        })
    }

    /// Writes `data` to `name` in the directory (replacing the previous input).
    fn write(&self, name: &str, data: &[u8]) -> Option<PathBuf> {
        let p = self.path.join(name);
        std::fs::write(&p, data).ok()?;
        Some(p)
    }
}

impl Drop for Ctx {
    fn drop(&mut self) {
        if std::process::id() != self.owner {
            // A forked child (afl): the directory belongs to the fork server.
            std::mem::forget(self.dir.take());
        }
    }
}

impl Default for Ctx {
    fn default() -> Self {
        Self::new()
    }
}

/// Whether to say what happened to each input on stderr (`SPOTS_FUZZ_DEBUG=1`; for looking
/// at a corpus, never set under afl).
fn debugging() -> bool {
    static ON: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ON.get_or_init(|| std::env::var_os("SPOTS_FUZZ_DEBUG").is_some())
}

fn debug(msg: &str) {
    if debugging() {
        eprintln!("  {msg}");
    }
}

/// The value of `r`, or `None` (saying why when debugging).
fn ok<T, E: std::fmt::Display>(stage: &str, r: Result<T, E>) -> Option<T> {
    match r {
        Ok(v) => Some(v),
        Err(e) => {
            if debugging() {
                let m = e.to_string();
                let cut: String = m.chars().take(300).collect();
                eprintln!("  {stage}: error: {cut}");
            }
            None
        }
    }
}

/// Target `scene`: scene JSON through `parse_scene` and `validate` (files resolve in the
/// fixture directory's `assets/scenes/`).
pub fn scene(ctx: &Ctx, data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Some(s) = ok("parse_scene", spots_core::load::parse_scene(text)) {
        ok(
            "validate",
            spots_core::load::validate(&s, &ctx.dir().join("assets/scenes")),
        );
    }
}

/// Target `query`: a query file (one query or an array) through `parse_queries`.
pub fn query(_ctx: &Ctx, data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    ok(
        "parse_queries",
        spots_reason::parse_queries(text, Path::new("fuzz-input.json")),
    );
}

/// Target `mjcf`: an MJCF file through the MuJoCo backend's `import_mjcf` (the file is
/// compiled by MuJoCo, then read back into convex parts). Without the MuJoCo backend in the
/// build it does nothing.
pub fn mjcf(ctx: &Ctx, data: &[u8]) {
    let Some(backend) = spots_physics::backend_by_name("mujoco") else {
        return;
    };
    // MuJoCo reads the file itself; a NUL would end its path string early.
    let Some(path) = ctx.write("input.xml", data) else {
        return;
    };
    let params = spots_core::scene::Params::default();
    let parts = vec![spots_core::geometry::ConvexPart {
        pose: spots_core::math::Pose::IDENTITY,
        shape: spots_core::geometry::ConvexShape::Sphere { radius: 0.02 },
    }];
    let target = spots_core::prepare::Body {
        name: "target".to_owned(),
        label: String::new(),
        attributes: Default::default(),
        mass: spots_core::geometry::mass_props(&parts, None, Some(0.03)),
        parts,
        pose: spots_core::math::Pose::IDENTITY,
        friction: 0.5,
        restitution: 0.0,
        fixed: false,
    };
    let request = spots_core::physics::MjcfRequest {
        file: &path,
        target_body: None,
        target: Some(&target),
        keyframe: None,
        keep_visual: false,
        params: &params,
    };
    ok("import_mjcf", backend.import_mjcf(&request));
    ok(
        "import_mjcf(keep_visual)",
        backend.import_mjcf(&spots_core::physics::MjcfRequest {
            keep_visual: true,
            ..request
        }),
    );
    // Once more naming the first body and keyframe the file declares, to reach the
    // target-body and keyframe paths.
    let text = String::from_utf8_lossy(data);
    let body = attr_after(&text, "<body", "name");
    let key = attr_after(&text, "<key", "name");
    if body.is_some() || key.is_some() {
        ok(
            "import_mjcf(body, key)",
            backend.import_mjcf(&spots_core::physics::MjcfRequest {
                target_body: body.as_deref(),
                target: if body.is_some() { None } else { Some(&target) },
                keyframe: key.as_deref(),
                ..request
            }),
        );
    }
}

/// The value of attribute `attr` in the first element that starts with `tag`.
fn attr_after(text: &str, tag: &str, attr: &str) -> Option<String> {
    let start = text.find(tag)?;
    let rest = &text[start..];
    let end = rest.find('>').unwrap_or(rest.len());
    let elem = &rest[..end];
    let pat = format!("{attr}=\"");
    let a = elem.find(&pat)? + pat.len();
    let len = elem[a..].find('"')?;
    Some(elem[a..a + len].to_owned())
}

/// Target `urdf`: a URDF file as the target's geometry (`convex_parts`, then the target of a
/// tiny scene placed by one rapier rollout, see [`place_target`]).
pub fn urdf(ctx: &Ctx, data: &[u8]) {
    if ctx.write("input.urdf", data).is_none() {
        return;
    }
    place_target(ctx, json!({"type": "urdf", "file": "input.urdf"}));
}

/// Target `mesh_obj`: OBJ bytes as a mesh target (convex hull; a convex decomposition instead
/// when the input's length is a multiple of 8).
pub fn mesh_obj(ctx: &Ctx, data: &[u8]) {
    mesh(ctx, data, "input.obj");
}

/// Target `mesh_stl`: STL bytes (ASCII or binary) as a mesh target, as [`mesh_obj`].
pub fn mesh_stl(ctx: &Ctx, data: &[u8]) {
    mesh(ctx, data, "input.stl");
}

fn mesh(ctx: &Ctx, data: &[u8], name: &str) {
    if ctx.write(name, data).is_none() {
        return;
    }
    // Decomposition (parry's VHACD) costs a hundred times a hull, so only one input in
    // eight takes it, at a coarse resolution.
    let collision = if data.len().is_multiple_of(8) {
        json!({"method": "decompose", "resolution": 8, "concavity": 0.05, "max_parts": 2})
    } else {
        json!({"method": "convex_hull"})
    };
    place_target(
        ctx,
        json!({"type": "mesh", "file": name, "scale": [1.0, 1.0, 1.0], "collision": collision}),
    );
}

/// Builds the target's convex parts, then verifies a tiny scene with it on a floor: one
/// candidate, one short rapier rollout (about ten steps), so that the parts also go through
/// validation, mass properties, placement (parry shape casts) and the physics world.
fn place_target(ctx: &Ctx, geometry: Value) {
    let Some(g) = ok(
        "geometry",
        serde_json::from_value::<spots_core::scene::Geometry>(geometry.clone()),
    ) else {
        return;
    };
    let mut cache = spots_core::geometry::MeshCache::default();
    let parts = spots_core::geometry::convex_parts(&g, "target.geometry", ctx.dir(), &mut cache);
    let Some(parts) = ok("convex_parts", parts) else {
        return;
    };
    let _ = spots_core::geometry::mass_props(&parts, None, None);
    let scene = json!({
        "version": 1,
        "objects": [{"name": "floor", "label": "floor", "fixed": true,
                     "pose": {"position": [0.0, 0.0, -0.05]},
                     "geometry": {"type": "box", "size": [2.0, 2.0, 0.1]}}],
        "target": {"geometry": geometry, "orientations": [{"rpy_deg": [0.0, 0.0, 0.0]}]},
        "candidates": {"points": [[0.0, 0.0, 0.0]]},
        "params": {"timestep": 0.01, "sample_interval": 0.01, "settle_time": 0.05,
                   "perturbation": {"duration": 0.05, "kicks": 1},
                   "samples": 1, "modes": 1, "confirmations": 0}
    });
    run_verify(ctx, &scene);
}

/// Parses, validates and verifies a scene (JSON) with the rapier backend on the context's
/// one-thread pool, ignoring errors.
fn run_verify(ctx: &Ctx, scene: &Value) {
    let Some(s) = ok(
        "parse_scene",
        spots_core::load::parse_scene(&scene.to_string()),
    ) else {
        return;
    };
    let Some(src) = ok("from_scene", spots_core::load::from_scene(s, ctx.dir())) else {
        return;
    };
    let backend = spots_physics::RapierBackend::default();
    let opts = spots_core::VerifyOptions::default();
    let run = ctx
        .pool()
        .install(|| spots_core::verify(&src, &backend, &opts, &|_| {}));
    if let Some(r) = ok("verify", run) {
        debug(&format!(
            "verify: {} tested, {} stable, {} steps",
            r.result.stats.tested, r.result.stats.stable, r.result.stats.steps
        ));
    }
}

/// Reads the fuzz input as a stream of choices; past its end every read gives 0.
struct Bytes<'a> {
    data: &'a [u8],
    at: usize,
}

impl<'a> Bytes<'a> {
    fn new(data: &'a [u8]) -> Self {
        Self { data, at: 0 }
    }

    fn u8(&mut self) -> u8 {
        let b = self.data.get(self.at).copied().unwrap_or(0);
        self.at += 1;
        b
    }

    fn u64(&mut self) -> u64 {
        let mut b = [0u8; 8];
        for x in &mut b {
            *x = self.u8();
        }
        u64::from_le_bytes(b)
    }

    /// One of `n` choices (`n` >= 1).
    fn pick(&mut self, n: usize) -> usize {
        usize::from(self.u8()) % n
    }

    /// A number in `[lo, hi]` (16-bit resolution).
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        let v = u16::from_le_bytes([self.u8(), self.u8()]);
        lo + (hi - lo) * f64::from(v) / f64::from(u16::MAX)
    }

    /// A number near `nice` most of the time (0.25 to 2.24 times it), an edge case from a
    /// table sometimes (zero, negative, subnormal, past f32's range, huge, non-finite), and
    /// any f64 at all (8 raw bytes) now and then.
    fn wild(&mut self, nice: f64) -> f64 {
        const EDGES: [f64; 20] = [
            0.0,
            -1.0,
            1e-320,
            1e-300,
            1e-12,
            1e-6,
            1e-3,
            1e3,
            1e7,
            1e25,
            1e39,
            1e300,
            f64::MAX,
            f64::MIN_POSITIVE,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            -0.0,
            3.4e38,
            -1e39,
        ];
        match self.u8() {
            s @ 0..=199 => nice * (0.25 + f64::from(s) / 100.0),
            s @ 200..=239 => EDGES[usize::from(s - 200) % EDGES.len()],
            _ => f64::from_bits(self.u64()),
        }
    }

    /// `Some(wild(nice))` or nothing (the field left out).
    fn opt(&mut self, nice: f64) -> Option<f64> {
        if self.u8().is_multiple_of(2) {
            None
        } else {
            Some(self.wild(nice))
        }
    }
}

/// A number as JSON; non-finite numbers become strings so that the scene still parses up to
/// that field (and is rejected there, as it would be from a file).
fn num(v: f64) -> Value {
    serde_json::Number::from_f64(v).map_or_else(|| Value::String(v.to_string()), Value::Number)
}

fn arr(v: &[f64]) -> Value {
    Value::Array(v.iter().map(|x| num(*x)).collect())
}

/// Target `verify_tiny`: a fixed tiny scene (a table, optionally a loose block on it, and a
/// target of one of five shapes) whose sizes, masses, frictions, poses, candidates and
/// parameters come from the input, verified with the rapier backend.
///
/// The input picks geometry and physical numbers freely (edge cases included), but the
/// schedule is bounded so that one exec stays short: timestep 1/240 to 1/30 s, settle time and
/// perturbation at most 0.3 s each (at most about 150 steps a rollout), at most 2 points x 2
/// orientations x 2 yaws, or `on` the table with a spacing of at least 0.2 m on a table of
/// at most 0.6 m, and at most 1 confirmation.
pub fn verify_tiny(ctx: &Ctx, data: &[u8]) {
    run_verify(ctx, &tiny_scene(data));
}

/// The scene that [`verify_tiny`] verifies for `data` (also for reports: print it to see
/// what an input means).
pub fn tiny_scene(data: &[u8]) -> Value {
    let mut b = Bytes::new(data);
    let p = |nice: f64, b: &mut Bytes| b.wild(nice);

    let on_mode = b.u8().is_multiple_of(4);
    let table_size = if on_mode {
        [b.range(0.2, 0.6), b.range(0.2, 0.6), b.range(0.01, 0.1)]
    } else {
        [p(0.8, &mut b), p(0.6, &mut b), p(0.04, &mut b)]
    };
    let table_z = b.range(0.0, 1.0);
    let mut table = json!({"name": "table", "label": "table", "fixed": true,
        "pose": {"position": [0.0, 0.0, table_z]},
        "geometry": {"type": "box", "size": arr(&table_size)}});
    if let Some(f) = b.opt(0.6) {
        table["friction"] = num(f);
    }
    if b.u8().is_multiple_of(3) {
        table["pose"]["rpy_deg"] = arr(&[b.range(-30.0, 30.0), b.range(-30.0, 30.0), 0.0]);
    }
    let top = table_z + table_size[2] / 2.0;
    let mut objects = vec![table];
    if b.u8().is_multiple_of(3) {
        let s = [p(0.05, &mut b), p(0.05, &mut b), p(0.05, &mut b)];
        let mut block = json!({"name": "block", "label": "block", "fixed": false,
            "pose": {"position": [b.range(-0.3, 0.3), b.range(-0.3, 0.3), top + s[2] / 2.0 + 0.001]},
            "geometry": {"type": "box", "size": arr(&s)}});
        if let Some(m) = b.opt(0.2) {
            block["mass"] = num(m);
        }
        objects.push(block);
    }

    let geometry = match b.pick(5) {
        0 => {
            json!({"type": "box", "size": arr(&[p(0.05, &mut b), p(0.05, &mut b), p(0.05, &mut b)])})
        }
        1 => json!({"type": "sphere", "radius": num(p(0.03, &mut b))}),
        2 => {
            json!({"type": "cylinder", "radius": num(p(0.03, &mut b)), "length": num(p(0.08, &mut b))})
        }
        3 => {
            json!({"type": "capsule", "radius": num(p(0.02, &mut b)), "length": num(p(0.06, &mut b))})
        }
        _ => json!({"type": "compound", "parts": [
            {"geometry": {"type": "box", "size": arr(&[p(0.06, &mut b), p(0.02, &mut b), p(0.02, &mut b)])}},
            {"pose": {"position": [0.0, 0.0, num(p(0.02, &mut b))]},
             "geometry": {"type": "sphere", "radius": num(p(0.015, &mut b))}}]}),
    };
    let mut orientations = vec![json!({"name": "a", "rpy_deg": [0.0, 0.0, 0.0]})];
    if b.u8() % 2 == 1 {
        orientations.push(json!({"name": "b", "quaternion": arr(&[
            p(0.7, &mut b), p(0.7, &mut b), b.range(-1.0, 1.0), b.range(-1.0, 1.0)])}));
    }
    let mut target = json!({"geometry": geometry, "orientations": orientations});
    match b.pick(3) {
        0 => {}
        1 => target["mass"] = num(p(0.1, &mut b)),
        _ => target["density"] = num(p(500.0, &mut b)),
    }
    if let Some(f) = b.opt(0.6) {
        target["friction"] = num(f);
    }
    if let Some(r) = b.opt(0.1) {
        target["restitution"] = num(r);
    }

    let mut candidates = if on_mode {
        json!({"on": ["table"], "spacing": num(b.range(0.2, 0.5))})
    } else {
        let n = 1 + b.pick(2);
        let pts: Vec<Value> = (0..n)
            .map(|_| {
                arr(&[
                    b.range(-0.5, 0.5),
                    b.range(-0.5, 0.5),
                    top + b.range(-0.05, 0.1),
                ])
            })
            .collect();
        json!({"points": pts})
    };
    if b.u8() % 2 == 1 {
        let yaws: Vec<f64> = (0..1 + b.pick(2)).map(|_| b.range(-360.0, 360.0)).collect();
        candidates["yaw_deg"] = arr(&yaws);
    }

    let timestep = [1.0 / 240.0, 1.0 / 120.0, 1.0 / 60.0, 1.0 / 30.0][b.pick(4)];
    let criterion = if b.u8().is_multiple_of(2) {
        json!({"type": "pose_drift", "max_tilt_deg": num(p(20.0, &mut b)), "max_drift": num(p(0.03, &mut b))})
    } else {
        json!({"type": "spots_paper", "sigma": num(p(0.02, &mut b))})
    };
    let params = json!({
        "timestep": timestep,
        "sample_interval": timestep * (1 + b.pick(4)) as f64,
        "settle_time": b.range(timestep, 0.3),
        "perturbation": {"duration": b.range(timestep, 0.3), "kicks": b.pick(4),
                         "linear": num(p(0.05, &mut b)), "angular": num(p(0.3, &mut b))},
        "rest_linear": num(p(0.03, &mut b)),
        "rest_angular": num(p(0.15, &mut b)),
        "rest_time": b.range(timestep, 0.2),
        "criterion": criterion,
        "placement": {"lift": num(p(0.05, &mut b)), "gap": num(p(0.002, &mut b)),
                      "max_drop": num(p(0.3, &mut b))},
        "seed": b.u64(),
        "beta": b.range(0.0, 1.0),
        "receptacle_radius": num(p(0.1, &mut b)),
        "kde_bandwidth": num(p(0.03, &mut b)),
        "samples": 1 + b.pick(4),
        "modes": b.pick(3),
        "confirmations": b.pick(2),
    });
    json!({
        "version": 1,
        "objects": objects,
        "target": target,
        "candidates": candidates,
        "params": params,
    })
}
