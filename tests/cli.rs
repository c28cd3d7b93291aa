//! End-to-end tests of `spots-cli`: example scenes, determinism, and bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn cli(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_spots-cli"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("spots-cli runs")
}

fn verify_json(scene: &str, extra: &[&str]) -> serde_json::Value {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out.json");
    let mut args = vec![
        "verify",
        scene,
        "--quiet",
        "--json",
        out.to_str().expect("utf-8"),
    ];
    args.extend_from_slice(extra);
    let o = cli(&args);
    assert!(
        o.status.success(),
        "{scene}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&std::fs::read(&out).expect("json written")).expect("valid json")
}

#[test]
fn every_example_scene_verifies_end_to_end() {
    for size in ["small", "medium", "large"] {
        let scene = format!("assets/scenes/dish_rack_{size}.json");
        let v = verify_json(&scene, &["--reasoner", "none"]);
        let stats = &v["stats"];
        assert!(stats["tested"].as_u64().expect("tested") >= 500, "{scene}");
        let cands = v["candidates"].as_array().expect("candidates");
        assert_eq!(cands.len(), 10, "{scene}: 10 samples by default");
        let tested = v["tested"].as_array().expect("tested");
        for c in cands {
            assert_eq!(c["stable"], true);
            let q = c["quaternion"].as_array().expect("quaternion");
            assert_eq!(q.len(), 4);
            // Every returned pose is the start pose of a verified rollout.
            let i = c["index"].as_u64().expect("index") as usize;
            assert_eq!(tested[i]["stable"], true);
            assert_eq!(tested[i]["start"]["position"], c["position"]);
            assert_eq!(tested[i]["start"]["quaternion"], c["quaternion"]);
            assert!(c["density"].as_f64().expect("density") > 0.0);
        }
        for t in tested {
            assert!(t["end"].is_string(), "every candidate says why it ended");
        }
    }
}

#[test]
fn table_goes_to_stdout() {
    let o = cli(&["verify", "tests/scenes/box_on_plane.json", "--quiet"]);
    assert!(o.status.success());
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("2 candidates tested"), "{s}");
    assert!(s.contains("quaternion [w, x, y, z]"), "{s}");
}

#[test]
fn table_says_how_ranks_and_margins_are_read() {
    let o = cli(&["verify", "tests/scenes/box_on_plane.json", "--quiet"]);
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("ranked by density, highest first"), "{s}");
    assert!(
        s.contains("margin = r_s = min(1 - tilt/20 deg, 1 - drift/0.03 m)"),
        "{s}"
    );
}

#[test]
fn json_dash_writes_the_result_to_stdout_and_the_table_to_stderr() {
    let o = cli(&[
        "verify",
        "tests/scenes/box_on_plane.json",
        "--quiet",
        "--json",
        "-",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("stdout is the JSON");
    assert_eq!(v["stats"]["tested"], 2);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("2 candidates tested"), "{err}");
    assert!(!root().join("-").exists(), "no file called '-'");
    // `reason --json -` prints the answers as without the option.
    let o = cli(&[
        "reason",
        "assets/queries/category_shelf_color.json",
        "--json",
        "-",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("stdout is the JSON");
    assert!(v["ranked"].is_array(), "{v}");
    // A recording cannot go to stdout.
    let o = cli(&[
        "verify",
        "tests/scenes/box_on_plane.json",
        "--quiet",
        "--record",
        "-",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--record"));
}

#[test]
fn each_file_written_is_named_on_stderr() {
    let dir = tempfile::tempdir().expect("tempdir");
    let json = dir.path().join("out.json");
    let mcap = dir.path().join("run.mcap");
    let o = cli(&[
        "verify",
        "tests/scenes/box_on_plane.json",
        "--quiet",
        "--json",
        json.to_str().expect("utf-8"),
        "--record",
        mcap.to_str().expect("utf-8"),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(&format!("wrote result: {}", json.display())),
        "{err}"
    );
    assert!(
        err.contains(&format!("wrote recording: {}", mcap.display())),
        "{err}"
    );
    assert!(json.is_file() && mcap.is_file());
}

#[test]
fn no_stable_placement_exits_3_with_its_outputs_written() {
    let dir = tempfile::tempdir().expect("tempdir");
    let json = dir.path().join("out.json");
    let o = cli(&[
        "verify",
        "tests/scenes/sphere_on_slope.json",
        "--quiet",
        "--json",
        json.to_str().expect("utf-8"),
    ]);
    assert_eq!(
        o.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("no stable placement found"));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&json).expect("written")).expect("json");
    assert_eq!(v["candidates"].as_array().map(Vec::len), Some(0));
    assert_eq!(v["stats"]["tested"], 1);
}

fn strip_timings(mut v: serde_json::Value) -> serde_json::Value {
    let stats = v["stats"].as_object_mut().expect("stats");
    for k in [
        "wall_seconds",
        "rollout_seconds",
        "rollouts_per_second",
        "threads",
    ] {
        stats.remove(k);
    }
    v
}

#[test]
fn same_seed_gives_identical_json_with_one_and_two_threads() {
    let scene = "assets/scenes/dish_rack_small.json";
    let a = strip_timings(verify_json(
        scene,
        &["--threads", "1", "--seed", "7", "--reasoner", "none"],
    ));
    let b = strip_timings(verify_json(
        scene,
        &["--threads", "2", "--seed", "7", "--reasoner", "none"],
    ));
    assert!(a == b, "results differ between 1 and 2 threads");
    let c = strip_timings(verify_json(
        scene,
        &["--threads", "2", "--seed", "8", "--reasoner", "none"],
    ));
    assert!(
        a["candidates"] != c["candidates"] || a["tested"] != c["tested"],
        "the seed matters"
    );
}

/// Writes `scene` (JSON text) into a temp dir next to a copy of the plate mesh.
fn bad_scene(text: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("scene.json");
    std::fs::write(&p, text).expect("write");
    (dir, p)
}

fn base_scene() -> serde_json::Value {
    serde_json::from_str(
        &std::fs::read_to_string(root().join("tests/scenes/box_on_plane.json")).expect("read"),
    )
    .expect("json")
}

fn expect_bad(text: &str, field: &str, what: &str) {
    let (_d, p) = bad_scene(text);
    let o = cli(&["verify", p.to_str().expect("utf-8"), "--quiet"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(2),
        "expected exit 2 for {field}: {err}"
    );
    assert!(err.contains("scene.json"), "names the file: {err}");
    assert!(err.contains(field), "names the field {field}: {err}");
    assert!(err.contains(what), "says {what:?}: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn malformed_json_exits_2() {
    expect_bad("{\"objects\": [", "objects", "malformed JSON");
}

#[test]
fn unknown_field_exits_2_naming_it() {
    let mut v = base_scene();
    v["params"] = serde_json::json!({"timestpe": 0.01});
    expect_bad(&v.to_string(), "params", "timestpe");
}

#[test]
fn non_finite_number_exits_2() {
    let text = base_scene()
        .to_string()
        .replace("\"density\":600.0", "\"density\":1e999");
    expect_bad(&text, "target.density", "");
}

#[test]
fn non_positive_size_exits_2() {
    let mut v = base_scene();
    v["target"]["geometry"]["size"][1] = serde_json::json!(0.0);
    expect_bad(&v.to_string(), "target.geometry.size[1]", "out of range");
}

#[test]
fn non_positive_mass_exits_2() {
    let mut v = base_scene();
    v["target"].as_object_mut().expect("obj").remove("density");
    v["target"]["mass"] = serde_json::json!(-1.0);
    expect_bad(&v.to_string(), "target.mass", "out of range");
}

#[test]
fn missing_mesh_file_exits_2() {
    let mut v = base_scene();
    v["target"]["geometry"] = serde_json::json!({"type": "mesh", "file": "nope.obj"});
    expect_bad(&v.to_string(), "target.geometry.file", "file not found");
}

#[test]
fn empty_candidate_set_exits_2() {
    let mut v = base_scene();
    v["candidates"] = serde_json::json!({"points": []});
    expect_bad(&v.to_string(), "candidates.points", "empty candidate set");
}

#[test]
fn unknown_object_in_on_exits_2() {
    let mut v = base_scene();
    v["candidates"] = serde_json::json!({"on": ["ground", "sofa"]});
    expect_bad(
        &v.to_string(),
        "candidates.on[1]",
        "unknown object \"sofa\"",
    );
}

#[test]
fn zero_quaternion_exits_2() {
    let mut v = base_scene();
    v["target"]["orientations"] = serde_json::json!([{"quaternion": [0, 0, 0, 0]}]);
    expect_bad(
        &v.to_string(),
        "target.orientations[0].quaternion",
        "must have a non-zero, finite norm",
    );
}

#[test]
fn unknown_backend_exits_2() {
    let o = cli(&[
        "verify",
        "tests/scenes/box_on_plane.json",
        "--backend",
        "bullet",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--backend"));
}

#[test]
fn json_output_is_written_whole_or_not_at_all() {
    // A bad scene leaves no output file behind.
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("never.json");
    let o = cli(&[
        "verify",
        "does/not/exist.json",
        "--json",
        out.to_str().expect("utf-8"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!out.exists());
    // Writing into a missing directory is a runtime failure (exit 1), not a panic.
    let o = cli(&[
        "verify",
        "tests/scenes/box_on_plane.json",
        "--quiet",
        "--json",
        "/nonexistent-dir/out.json",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"));
}

#[test]
fn schema_is_up_to_date() {
    let want = spots_core::schema::scene_schema_json();
    let path = root().join("docs/scene.schema.json");
    if std::env::var_os("SPOTS_BLESS").is_some() {
        std::fs::write(&path, &want).expect("write schema");
    }
    let have = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        have == want,
        "docs/scene.schema.json is stale: regenerate with `SPOTS_BLESS=1 cargo test -p spots-cli --test cli schema`"
    );
}

#[test]
fn embed_example_runs() {
    // `cargo test --workspace` builds the workspace's examples beside this binary; a run
    // of this crate's tests alone builds it first. Running the binary itself keeps a nested
    // cargo (and its rustc probes, cached in the target directory) out of the test.
    let exe = Path::new(env!("CARGO_BIN_EXE_spots-cli"))
        .parent()
        .expect("target dir")
        .join("examples/embed");
    if !exe.is_file() {
        let b = Command::new(env!("CARGO"))
            .args([
                "build",
                "--quiet",
                "--release",
                "-p",
                "spots-physics",
                "--example",
                "embed",
            ])
            .current_dir(root())
            .output()
            .expect("cargo runs");
        assert!(b.status.success(), "{}", String::from_utf8_lossy(&b.stderr));
    }
    let o = Command::new(&exe).output().expect("the example runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("stable"));
}

/// `compare` runs both backends on the physics sanity cases: every case agrees, the table
/// goes to stdout, and the JSON names each case with both engines' stable counts.
#[cfg(feature = "mujoco")]
#[test]
fn compare_prints_and_writes_the_agreement_table() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("compare.json");
    let scenes = [
        "tests/scenes/box_on_plane.json",
        "tests/scenes/box_on_edge.json",
        "tests/scenes/plate_in_wide_gap.json",
    ];
    let mut args = vec!["compare"];
    args.extend_from_slice(&scenes);
    args.extend_from_slice(&["--min-agreement", "100", "--json"]);
    args.push(out.to_str().expect("utf-8"));
    let o = cli(&args);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(stdout.contains("agreement"), "{stdout}");
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&out).expect("json written")).expect("valid json");
    let cases = v.as_array().expect("a list of cases");
    assert_eq!(cases.len(), scenes.len());
    // Known verdicts: the box on the plane stays (both poses), the others fall.
    let want_stable = [2, 0, 0];
    for ((case, scene), want) in cases.iter().zip(scenes).zip(want_stable) {
        assert_eq!(case["scene"], scene);
        assert_eq!(case["backends"], serde_json::json!(["rapier", "mujoco"]));
        assert_eq!(case["agreement_percent"], 100.0, "{case}");
        assert_eq!(case["stable"], serde_json::json!([want, want]), "{case}");
        assert_eq!(case["disagreements"], serde_json::json!([]));
        assert!(stdout.contains(scene), "{stdout}");
    }
}

/// `--min-agreement` turns a case below the threshold into exit code 1, naming it. The small
/// rack's two engines disagree on a few percent of its plates (docs/mujoco.md).
#[cfg(feature = "mujoco")]
#[test]
fn compare_below_min_agreement_exits_1() {
    let o = cli(&[
        "compare",
        "assets/scenes/dish_rack_small.json",
        "--min-agreement",
        "99.9",
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("dish_rack_small"), "{stderr}");
}

/// The 12 first concave-mesh cases include a mesh on which parry's convex decomposition
/// panics (the generator draws it again): a panic caught and turned into an error prints
/// nothing, no backtrace on the user's terminal.
#[test]
fn caught_library_panics_print_nothing() {
    let o = cli(&[
        "truth",
        "--cases",
        "12",
        "--family",
        "concave_mesh",
        "--backends",
        "rapier",
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(String::from_utf8_lossy(&o.stdout).contains("| concave_mesh | 12 "));
}

#[test]
fn truth_runs_a_seeded_subset_and_rejects_bad_arguments() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("truth.json");
    let o = cli(&[
        "truth",
        "--cases",
        "2",
        "--family",
        "ledge,symmetric",
        "--backends",
        "rapier",
        "--json",
        out.to_str().expect("utf-8 path"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).expect("report")).expect("json");
    assert_eq!(r["families"].as_array().map(Vec::len), Some(2));
    assert_eq!(r["families"][0]["engines"][0]["cases"], 2);
    assert!(String::from_utf8_lossy(&o.stdout).contains("| ledge |"));
    for (args, field) in [
        (vec!["truth", "--cases", "0"], "--cases"),
        (vec!["truth", "--family", "nope"], "--family"),
        (vec!["truth", "--backends", "bullet"], "--backends"),
        (vec!["truth", "--min-accuracy", "2"], "--min-accuracy"),
    ] {
        let o = cli(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(
            String::from_utf8_lossy(&o.stderr).contains(field),
            "{args:?}"
        );
    }
}

#[test]
fn reason_echoes_ids_writes_json_atomically_and_names_queries_in_warnings() {
    let dir = tempfile::tempdir().expect("tempdir");
    let q = dir.path().join("q.json");
    // The second query's instruction asks for colour, which its target lacks: a warning.
    std::fs::write(
        &q,
        r#"[
  {"id": "kitchen-1", "target": {"label": "novel"},
   "receptacles": [{"name": "bowl", "label": "fruit bowl"}, {"name": "shelf", "label": "bookshelf"}]},
  {"id": "kitchen-2", "target": {"label": "pear"}, "instruction": "sort by colour",
   "receptacles": [{"name": "red", "label": "bin", "attributes": {"color": "red"}},
                   {"name": "green", "label": "bin", "attributes": {"color": "green"}}]}
]"#,
    )
    .expect("write");
    let out = dir.path().join("answers.json");
    let o = cli(&[
        "reason",
        q.to_str().expect("utf-8"),
        "--json",
        out.to_str().expect("utf-8"),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("query [0] (id \"kitchen-1\"): novel -> shelf"),
        "{stdout}"
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains(&format!("wrote 2 answers: {}", out.display())),
        "{stderr}"
    );
    assert!(
        stderr.contains("warning: query [1] (id \"kitchen-2\"):"),
        "{stderr}"
    );
    let answers: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).expect("answers")).expect("json");
    assert_eq!(answers[0]["id"], "kitchen-1");
    assert_eq!(answers[1]["id"], "kitchen-2");
    assert_eq!(answers[0]["ranked"][0]["name"], "shelf");
    // No temporary file is left beside the output.
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .expect("dir")
        .filter_map(Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".part"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
    // A bad id is bad input, named with its line and column; nothing is written.
    std::fs::write(
        &q,
        r#"{"id": "", "target": {"label": "apple"}, "receptacles": [{"name": "a", "label": "b"}]}"#,
    )
    .expect("write");
    let out2 = dir.path().join("never.json");
    let o = cli(&[
        "reason",
        q.to_str().expect("utf-8"),
        "--json",
        out2.to_str().expect("utf-8"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("id: id is empty") && stderr.contains("line 1"),
        "{stderr}"
    );
    assert!(!out2.exists());
}

/// `verify --shard K/N --partial` and `combine` give exactly `verify --exhaustive --json`
/// (reasoning included), apart from timings; partials that do not make one query exit 2
/// naming why.
#[test]
fn sharded_verify_and_combine_equal_one_verify() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = "assets/scenes/category_shelf.json";
    let want = strip_timings(verify_json(scene, &["--seed", "5", "--exhaustive"]));
    let part = |k: usize| dir.path().join(format!("part-{k}.json"));
    for k in 1..=3 {
        let shard = format!("{k}/3");
        let p = part(k);
        let o = cli(&[
            "verify",
            scene,
            "--quiet",
            "--seed",
            "5",
            "--shard",
            &shard,
            "--partial",
            p.to_str().expect("utf-8"),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(
            String::from_utf8_lossy(&o.stderr).contains(&format!("shard {k}/3")),
            "a line names the file written"
        );
    }
    let out = dir.path().join("combined.json");
    let parts: Vec<String> = (1..=3).map(|k| part(k).display().to_string()).collect();
    let mut args = vec![
        "combine",
        scene,
        "--seed",
        "5",
        "--json",
        out.to_str().expect("utf-8"),
    ];
    args.extend(parts.iter().map(String::as_str));
    let o = cli(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let got: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&out).expect("written")).expect("json");
    assert_eq!(strip_timings(got), want);

    // A shard missing, a partial given twice, another seed, a file that is no partial.
    let run = |args: &[&str]| {
        let o = cli(args);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let e = run(&["combine", scene, "--seed", "5", &parts[0], &parts[2]]);
    assert!(e.contains("shards missing: 2/3"), "{e}");
    let e = run(&[
        "combine", scene, "--seed", "5", &parts[0], &parts[1], &parts[2], &parts[1],
    ]);
    assert!(e.contains("part-2.json") && e.contains("also in"), "{e}");
    let e = run(&[
        "combine", scene, "--seed", "6", &parts[0], &parts[1], &parts[2],
    ]);
    assert!(e.contains("part-1.json: fingerprint"), "{e}");
    let e = run(&["combine", scene, "--seed", "5", scene]);
    assert!(
        e.contains("category_shelf.json") && e.contains("not a SPOTS partial"),
        "{e}"
    );
    let e = run(&["verify", scene, "--shard", "0/3", "--partial", "x.json"]);
    assert!(e.contains("--shard") && e.contains("1-based"), "{e}");
}

#[test]
fn the_urdf_cabinet_example_verifies_with_its_drawer_open() {
    let v = verify_json("assets/scenes/cabinet_urdf.json", &["--reasoner", "none"]);
    let tested = v["tested"].as_array().expect("tested");
    let stable_at = |pred: &dyn Fn(f64, f64, f64) -> bool| {
        tested
            .iter()
            .filter(|t| t["stable"] == true)
            .filter(|t| {
                let p = t["start"]["position"].as_array().expect("position");
                let c = |i: usize| p[i].as_f64().expect("f64");
                pred(c(0), c(1), c(2))
            })
            .count()
    };
    // In the open drawer (out in front of the cabinet, on its bottom at z = 0.04), on the
    // shelves inside, and on top.
    assert!(stable_at(&|_, y, z| y < -0.21 && z < 0.2) > 0, "drawer");
    assert!(
        stable_at(&|_, y, z| y > -0.2 && (0.3..0.6).contains(&z)) > 0,
        "lower shelf"
    );
    assert!(stable_at(&|_, _, z| z > 0.9) > 0, "top");
}

/// A scene in a temporary folder whose URDF (a copy of the cabinet's) is away from its
/// package, so its `package://` meshes resolve only through the environment.
fn cabinet_away_from_its_package() -> (tempfile::TempDir, PathBuf) {
    let d = tempfile::tempdir().expect("tempdir");
    std::fs::copy(
        root().join("assets/urdf/cabinet_description/urdf/cabinet.urdf"),
        d.path().join("cabinet.urdf"),
    )
    .expect("copy");
    let scene = serde_json::json!({
        "version": 1,
        "objects": [
            {"name": "floor", "fixed": true, "pose": {"position": [0.0, 0.0, -0.05]},
             "geometry": {"type": "box", "size": [2.0, 2.0, 0.1]}},
            {"name": "cabinet", "fixed": true,
             "geometry": {"type": "urdf", "file": "cabinet.urdf"}}
        ],
        "target": {"name": "jar", "geometry": {"type": "cylinder", "radius": 0.025, "length": 0.09},
                   "mass": 0.15, "orientations": [{"name": "upright"}]},
        "candidates": {"points": [[0.0, 0.0, 0.4], [0.1, 0.0, 0.4]]}
    });
    let path = d.path().join("scene.json");
    std::fs::write(&path, scene.to_string()).expect("write");
    (d, path)
}

fn verify_with_env(scene: &Path, env: &[(&str, &Path)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_spots-cli"));
    c.args([
        "verify",
        scene.to_str().expect("utf-8"),
        "--quiet",
        "--reasoner",
        "none",
    ])
    .current_dir(root())
    .env_remove("ROS_PACKAGE_PATH")
    .env_remove("AMENT_PREFIX_PATH");
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("spots-cli runs")
}

#[test]
fn package_urls_resolve_through_ros_package_path_and_ament_prefix_path() {
    let (d, scene) = cabinet_away_from_its_package();
    let o = verify_with_env(&scene, &[]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("scene.json") && e.contains("objects[1].geometry.file"),
        "{e}"
    );
    assert!(
        e.contains("package://cabinet_description/meshes/board.obj") && e.contains("tried"),
        "{e}"
    );

    // ROS 1: a folder of packages.
    let o = verify_with_env(&scene, &[("ROS_PACKAGE_PATH", &root().join("assets/urdf"))]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    // ROS 2: an install prefix with share/NAME.
    let share = d.path().join("install/share/cabinet_description");
    std::fs::create_dir_all(share.join("meshes")).expect("mkdir");
    std::fs::copy(
        root().join("assets/urdf/cabinet_description/meshes/board.obj"),
        share.join("meshes/board.obj"),
    )
    .expect("copy");
    let o = verify_with_env(&scene, &[("AMENT_PREFIX_PATH", &d.path().join("install"))]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn exhaustive_simulates_every_placed_candidate_and_says_so() {
    let scene = "assets/scenes/dish_rack_small.json";
    let fine = verify_json(scene, &["--reasoner", "none"]);
    let full = verify_json(scene, &["--reasoner", "none", "--exhaustive"]);
    let skipped = fine["stats"]["ends"]["skipped"]
        .as_u64()
        .expect("some skipped");
    assert!(full["stats"]["ends"].get("skipped").is_none());
    assert_eq!(full["params"]["search"]["exhaustive"], true);
    assert_eq!(fine["params"]["search"]["exhaustive"], false);
    assert_eq!(
        fine["stats"]["simulated"].as_u64().unwrap() + skipped,
        full["stats"]["simulated"].as_u64().unwrap()
    );
    let o = cli(&["verify", scene, "--quiet", "--reasoner", "none"]);
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(
        table.contains(&format!("({skipped} skipped by coarse to fine")),
        "{table}"
    );
    // Shards simulate every candidate of theirs already.
    let o = cli(&[
        "verify",
        scene,
        "--exhaustive",
        "--shard",
        "1/2",
        "--partial",
        "-",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--exhaustive"));
}
