//! Regression tests of issue #12's repros: every one ends in its documented outcome (exit 2
//! naming the file and field, a capped warning, or a clean run), never a panic, a signal, a
//! hang or runaway memory. Each case runs under a 20 s timeout and a 3 GB address-space cap.

// setrlimit (a memory cap on the child) and kill (a SIGINT to it) are libc calls.
#![allow(unsafe_code)]

use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A small scene: a 2 m table and a block, two candidate points.
fn base() -> serde_json::Value {
    serde_json::json!({
        "version": 1,
        "objects": [{"name": "floor", "label": "table", "receptacle": true,
                     "geometry": {"type": "box", "size": [2, 2, 0.1]},
                     "pose": {"position": [0, 0, -0.05]}}],
        "target": {"name": "blk", "label": "block", "mass": 0.2,
                   "geometry": {"type": "box", "size": [0.1, 0.1, 0.05]},
                   "orientations": [{"rpy_deg": [0, 0, 0]}]},
        "candidates": {"points": [[0, 0, 0], [0.3, 0.3, 0]]},
        "params": {"seed": 0}
    })
}

/// Runs `spots-cli` with a time limit and a memory cap; the exit code, or -signal.
fn run(args: &[&str], dir: &Path) -> (i32, String) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_spots-cli"));
    cmd.args(args)
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    #[cfg(unix)]
    {
        use std::os::unix::process::CommandExt;
        // SAFETY: setrlimit is async-signal-safe; it only lowers this child's own limit.
        unsafe {
            cmd.pre_exec(|| {
                let lim = libc::rlimit {
                    rlim_cur: 3 << 30,
                    rlim_max: 3 << 30,
                };
                libc::setrlimit(libc::RLIMIT_AS, &lim);
                Ok(())
            });
        }
    }
    let mut child = cmd.spawn().expect("spots-cli starts");
    let t0 = Instant::now();
    loop {
        if let Some(status) = child.try_wait().expect("wait") {
            let mut err = String::new();
            std::io::Read::read_to_string(&mut child.stderr.take().expect("stderr"), &mut err)
                .expect("stderr");
            #[cfg(unix)]
            let code = {
                use std::os::unix::process::ExitStatusExt;
                status
                    .code()
                    .unwrap_or_else(|| -status.signal().unwrap_or(0))
            };
            #[cfg(not(unix))]
            let code = status.code().unwrap_or(-1);
            return (code, err);
        }
        if t0.elapsed() > Duration::from_secs(20) {
            let _ = child.kill();
            panic!("spots-cli {args:?} ran past 20 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Writes `scene` to a file, verifies it on `backend`, and returns (exit code, stderr).
fn verify(scene: &serde_json::Value, backend: &str) -> (i32, String) {
    let d = tempfile::tempdir().expect("tempdir");
    let f = d.path().join("scene.json");
    std::fs::write(&f, scene.to_string()).expect("write");
    run(
        &[
            "verify",
            f.to_str().expect("utf-8"),
            "--quiet",
            "--backend",
            backend,
        ],
        d.path(),
    )
}

fn backends() -> Vec<&'static str> {
    if cfg!(feature = "mujoco") {
        vec!["rapier", "mujoco"]
    } else {
        vec!["rapier"]
    }
}

/// Expects exit 2 with the scene file, `field` and `words` in the message.
fn bad(name: &str, scene: &serde_json::Value, field: &str, words: &str) {
    for b in backends() {
        let (code, err) = verify(scene, b);
        assert_eq!(code, 2, "{name} ({b}): exit {code}: {err}");
        assert!(err.contains("scene.json: "), "{name} ({b}): no file: {err}");
        assert!(err.contains(field), "{name} ({b}): no field {field}: {err}");
        assert!(err.contains(words), "{name} ({b}): no {words:?}: {err}");
        assert!(
            err.len() < 1200,
            "{name} ({b}): message too long: {}",
            err.len()
        );
    }
}

/// Verifies a scene given as text; expects exit 2 and returns the message.
fn refused(text: &str) -> String {
    let d = tempfile::tempdir().expect("tempdir");
    let f = d.path().join("scene.json");
    std::fs::write(&f, text).expect("write");
    let (code, err) = run(&["verify", f.to_str().expect("utf-8"), "--quiet"], d.path());
    assert_eq!(code, 2, "{err}");
    err
}

fn with(f: impl Fn(&mut serde_json::Value)) -> serde_json::Value {
    let mut s = base();
    f(&mut s);
    s
}

#[test]
fn sizes_steps_and_counts_past_the_limits_are_bad_input() {
    use serde_json::json;
    bad(
        "box size 1e39",
        &with(|s| s["objects"][0]["geometry"]["size"] = json!([1e39, 2, 0.1])),
        "objects[0].geometry.size[0]",
        "out of range",
    );
    bad(
        "target size 1e25",
        &with(|s| s["target"]["geometry"]["size"] = json!([0.1, 1e25, 0.1])),
        "target.geometry.size[1]",
        "1e25",
    );
    bad(
        "size 1e-320",
        &with(|s| s["target"]["geometry"]["size"] = json!([1e-320, 0.1, 0.1])),
        "target.geometry.size[0]",
        "[0.0001, 10000]",
    );
    bad(
        "timestep 1e-300",
        &with(|s| s["params"]["timestep"] = json!(1e-300)),
        "params.timestep",
        "1e-300",
    );
    bad(
        "timestep 1e-12, duration 1e5",
        &with(|s| {
            s["params"]["timestep"] = json!(1e-12);
            s["params"]["perturbation"] = json!({"duration": 1e5});
        }),
        "params.",
        "out of range",
    );
    bad(
        "steps per rollout",
        &with(|s| {
            s["params"]["timestep"] = json!(1e-5);
            s["params"]["settle_time"] = json!(10.0);
        }),
        "params.timestep",
        "the limit is 1e5",
    );
    bad(
        "settle_time 1e7",
        &with(|s| s["params"]["settle_time"] = json!(1e7)),
        "params.settle_time",
        "60",
    );
    bad(
        "duration 1e7",
        &with(|s| s["params"]["perturbation"] = json!({"duration": 1e7})),
        "params.perturbation.duration",
        "60",
    );
    bad(
        "search.coarse 0.5",
        &with(|s| s["params"]["search"] = json!({"coarse": 0.5})),
        "params.search.coarse",
        "[1, 16]",
    );
    bad(
        "search.refine 1e9",
        &with(|s| s["params"]["search"] = json!({"refine": 1e9})),
        "params.search.refine",
        "[0, 16]",
    );
    bad(
        "search.rounds 2^32-1",
        &with(|s| s["params"]["search"] = json!({"rounds": 4294967295u64})),
        "params.search.rounds",
        "64",
    );
    bad(
        "kicks 2^32-1",
        &with(|s| s["params"]["perturbation"] = json!({"kicks": 4294967295u64})),
        "params.perturbation.kicks",
        "1000",
    );
    bad(
        "spacing 1e-320",
        &with(|s| s["candidates"] = json!({"on": ["floor"], "spacing": 1e-320})),
        "candidates.spacing",
        "out of range",
    );
    bad(
        "spacing 1e-4 on a 2 m floor",
        &with(|s| s["candidates"] = json!({"on": ["floor"], "spacing": 1e-4})),
        "candidates.spacing",
        "ray casts",
    );
    bad(
        "a 1e6-point grid × 10 yaws",
        &with(|s| {
            s["candidates"] = json!({"grid": {"min": [-0.5, -0.5, 0], "max": [0.499, 0.499, 0],
                                              "spacing": 0.001},
                                     "yaw_deg": [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]});
        }),
        "candidates",
        "10 yaws",
    );
    bad(
        "1000 points × 100 orientations × 100 yaws",
        &with(|s| {
            let pts: Vec<_> = (0..1000)
                .map(|i| json!([f64::from(i) * 1e-3, 0, 0]))
                .collect();
            s["candidates"] = json!({"points": pts,
                                     "yaw_deg": (0..100).collect::<Vec<i32>>()});
            s["target"]["orientations"] = json!(
                (0..100)
                    .map(|i| json!({"rpy_deg": [0, 0, i]}))
                    .collect::<Vec<_>>()
            );
        }),
        "candidates",
        "100 orientations",
    );
    bad(
        "recorded poses",
        &with(|s| {
            s["candidates"] = json!({"on": ["floor"], "spacing": 0.005, "yaw_deg": [0, 90]});
            s["params"]["settle_time"] = json!(30.0);
        }),
        "candidates",
        "recorded poses",
    );
    bad(
        "mass 1e300",
        &with(|s| s["target"]["mass"] = json!(1e300)),
        "target.mass",
        "out of range",
    );
}

#[test]
fn strict_parsing_refuses_what_serde_would_read_as_something_else() {
    use serde_json::json;
    bad(
        "\"pose\": []",
        &with(|s| s["objects"][0]["pose"] = json!([])),
        "objects[0].pose",
        "found an array",
    );
    bad(
        "\"orientations\": [[]]",
        &with(|s| s["target"]["orientations"] = json!([[]])),
        "target.orientations[0]",
        "found an array",
    );
    // The tag after the fields: serde would buffer it and read 0 as the first variant.
    let mut s = base();
    s["target"]["geometry"] = json!({"size": [0.1, 0.1, 0.05]});
    let text = s.to_string().replace(
        "\"size\":[0.1,0.1,0.05]}",
        "\"size\":[0.1,0.1,0.05],\"type\":0}",
    );
    let err = refused(&text);
    assert!(
        err.contains("target.geometry.type") && err.contains("line 1 column"),
        "{err}"
    );
    // Duplicate keys, also inside a map, with line and column.
    let text = base().to_string().replace(
        "\"label\":\"table\"",
        "\"label\":\"table\",\n\"label\":\"desk\"",
    );
    let err = refused(&text);
    assert!(
        err.contains("duplicate key") && err.contains("line 2 column 1"),
        "{err}"
    );
    let text = base().to_string().replace(
        "\"label\":\"block\"",
        "\"label\":\"block\",\"attributes\":{\"colour\":\"red\",\"colour\":\"blue\"}",
    );
    let err = refused(&text);
    assert!(err.contains("target.attributes.colour"), "{err}");
    // A type error on a 1 MB string echoes at most about 100 characters of it.
    let mut s = base();
    s["objects"][0]["mass"] = json!("x".repeat(1 << 20));
    let err = refused(&s.to_string());
    assert!(err.len() < 1000, "{} bytes of message", err.len());
    // Validation errors carry the position of the field too.
    let text =
        serde_json::to_string_pretty(&with(|s| s["params"]["timestep"] = json!(-1))).expect("json");
    let err = refused(&text);
    assert!(
        err.contains("params.timestep") && err.contains(" at line "),
        "{err}"
    );
}

#[test]
fn names_labels_and_meshes_are_bad_input_not_runtime_failures() {
    use serde_json::json;
    bad(
        "NUL in a name",
        &with(|s| s["objects"][0]["name"] = json!("fl\u{0}oor")),
        "objects[0].name",
        "control character",
    );
    // A missing target label is fine without a reasoner, and exit 2 naming the scene
    // field with one (the scene declares a receptacle, so the embedded reasoner runs).
    let s = with(|s| {
        s["target"].as_object_mut().expect("target").remove("label");
    });
    bad("no target label", &s, "target.label", "reasoner");
    let d = tempfile::tempdir().expect("tempdir");
    let f = d.path().join("scene.json");
    std::fs::write(&f, s.to_string()).expect("write");
    let (code, err) = run(
        &[
            "verify",
            f.to_str().expect("utf-8"),
            "--quiet",
            "--reasoner",
            "none",
        ],
        d.path(),
    );
    assert_eq!(code, 0, "{err}");
    // A flat, coplanar mesh.
    std::fs::write(
        d.path().join("flat.obj"),
        "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0.1 0.1 0\nf 1 2 3\nf 2 4 3\n",
    )
    .expect("obj");
    let flat = with(|s| s["target"]["geometry"] = json!({"type": "mesh", "file": "flat.obj"}));
    std::fs::write(&f, flat.to_string()).expect("write");
    for b in backends() {
        let (code, err) = run(
            &[
                "verify",
                f.to_str().expect("utf-8"),
                "--quiet",
                "--backend",
                b,
            ],
            d.path(),
        );
        assert_eq!(code, 2, "{b}: {err}");
        assert!(
            err.contains("target.geometry.file") && err.contains("degenerate"),
            "{err}"
        );
    }
    // A mesh past the vertex limit says how to simplify it.
    let mut obj =
        std::io::BufWriter::new(std::fs::File::create(d.path().join("big.obj")).expect("obj"));
    for i in 0..200_001 {
        writeln!(obj, "v {} {} {}", i % 7, i % 11, i % 13).expect("w");
    }
    // Every vertex in a face: OBJ loading keeps only the vertices faces use.
    for i in (1..=200_001).step_by(3) {
        writeln!(obj, "f {i} {} {}", i + 1, (i + 2).min(200_001)).expect("w");
    }
    drop(obj);
    let big = with(|s| s["target"]["geometry"] = json!({"type": "mesh", "file": "big.obj"}));
    std::fs::write(&f, big.to_string()).expect("write");
    let (code, err) = run(&["verify", f.to_str().expect("utf-8"), "--quiet"], d.path());
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("200001 vertices") && err.to_lowercase().contains("simplify"),
        "{err}"
    );
}

#[test]
fn threads_are_capped_and_outputs_leave_no_temporaries() {
    let d = tempfile::tempdir().expect("tempdir");
    let f = d.path().join("scene.json");
    std::fs::write(&f, base().to_string()).expect("write");
    let (code, err) = run(
        &[
            "verify",
            f.to_str().expect("utf-8"),
            "--quiet",
            "--threads",
            "100000",
        ],
        d.path(),
    );
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("--threads") && err.contains("256"), "{err}");
    let (code, _) = run(
        &["verify", f.to_str().expect("utf-8"), "--threads", "0"],
        d.path(),
    );
    assert_eq!(code, 2);
    // A stale temporary of a dead writer goes on the next write; a failed write leaves none.
    let stale = d.path().join(".spots-99999999-out.json.AbCdEf.part");
    std::fs::write(&stale, "half").expect("write");
    let out = d.path().join("out.json");
    let rec = d.path().join("out.mcap");
    let (code, err) = run(
        &[
            "verify",
            f.to_str().expect("utf-8"),
            "--quiet",
            "--json",
            out.to_str().expect("utf-8"),
            "--record",
            rec.to_str().expect("utf-8"),
        ],
        d.path(),
    );
    assert_eq!(code, 0, "{err}");
    assert!(out.is_file() && rec.is_file());
    if Path::new("/proc/self").exists() {
        assert!(!stale.exists(), "stale temporary removed");
    }
    let left: Vec<_> = std::fs::read_dir(d.path())
        .expect("dir")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".part") || n.starts_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[cfg(unix)]
#[test]
fn ctrl_c_stops_the_run_and_removes_its_temporaries() {
    let d = tempfile::tempdir().expect("tempdir");
    let f = d.path().join("scene.json");
    let mut s = base();
    s["candidates"] = serde_json::json!({"on": ["floor"], "spacing": 0.01});
    s["params"]["perturbation"] = serde_json::json!({"duration": 5.0});
    std::fs::write(&f, s.to_string()).expect("write");
    let out = d.path().join("out.json");
    let mut child = Command::new(env!("CARGO_BIN_EXE_spots-cli"))
        .args([
            "verify",
            f.to_str().expect("utf-8"),
            "--quiet",
            "--json",
            out.to_str().expect("utf-8"),
            "--record",
            d.path().join("out.mcap").to_str().expect("utf-8"),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    std::thread::sleep(Duration::from_millis(1500));
    // SAFETY: sends SIGINT to our own child.
    unsafe {
        libc::kill(child.id() as i32, libc::SIGINT);
    }
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        assert!(t0.elapsed() < Duration::from_secs(5), "did not stop");
        std::thread::sleep(Duration::from_millis(10));
    };
    assert_eq!(status.code(), Some(130));
    let names: Vec<_> = std::fs::read_dir(d.path())
        .expect("dir")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, vec!["scene.json".to_owned()], "nothing left behind");
}

#[test]
fn a_scene_file_past_64_mib_is_refused_before_it_is_read() {
    let d = tempfile::tempdir().expect("tempdir");
    let f = d.path().join("scene.json");
    let text = base().to_string();
    let mut file = std::io::BufWriter::new(std::fs::File::create(&f).expect("create"));
    file.write_all(text.as_bytes()).expect("write");
    // Whitespace after the scene: the size alone must refuse it.
    file.write_all(&vec![b' '; 65 << 20]).expect("write");
    drop(file);
    let (code, err) = run(&["verify", f.to_str().expect("utf-8"), "--quiet"], d.path());
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("scene.json") && err.contains("64 MiB"),
        "{err}"
    );
}

#[test]
fn a_urdf_gets_the_same_checks_as_a_scene() {
    let d = tempfile::tempdir().expect("tempdir");
    let urdf = |size: &str, xyz: &str| {
        format!(
            r#"<robot name="r"><link name="a"><collision><origin xyz="{xyz}" rpy="0 0 0"/>
               <geometry><box size="{size}"/></geometry></collision></link></robot>"#
        )
    };
    for (size, xyz, words) in [
        ("nan 1 1", "0 0 0", "finite"),
        ("-1 1 1", "0 0 0", "out of range"),
        ("1e39 2 0.1", "0 0 0", "out of range"),
        ("0.1 0.1 0.1", "nan 0 1e30", "finite"),
    ] {
        std::fs::write(d.path().join("t.urdf"), urdf(size, xyz)).expect("urdf");
        let s = with(|s| {
            s["target"]["geometry"] = serde_json::json!({"type": "urdf", "file": "t.urdf"})
        });
        let f = d.path().join("scene.json");
        std::fs::write(&f, s.to_string()).expect("write");
        let (code, err) = run(&["verify", f.to_str().expect("utf-8"), "--quiet"], d.path());
        assert_eq!(code, 2, "{size} / {xyz}: {err}");
        assert!(
            err.contains("t.urdf") && err.contains(words),
            "{size} / {xyz}: {err}"
        );
    }
}
