//! Records a real run, reads the file back with the `mcap` crate, and checks schemas,
//! channels, message counts, metadata, and that poses decode to the run's values.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use foxglove::Decode;
use foxglove::messages::{FrameTransforms, Log, PointCloud, SceneUpdate};
use sha2::Digest;
use spots_core::VerifyRun;
use spots_record::{RecordError, RecordOptions, Role};

/// A table with a plate (mesh hull) lying on it, a post (cylinder), a knob (sphere), a
/// rail (capsule) and a loose block; a tall box as the target, tried on a grid that runs
/// past the table's edge, so some candidates are stable, some fall and some have no support.
fn scene_json(mesh: &Path) -> String {
    serde_json::json!({
        "version": 1,
        "objects": [
            {"name": "table", "label": "table", "fixed": true,
             "pose": {"position": [0.0, 0.0, 0.7]},
             "geometry": {"type": "box", "size": [0.5, 0.4, 0.04]}},
            {"name": "plate", "label": "plate", "fixed": true,
             "pose": {"position": [0.15, 0.1, 0.726]},
             "geometry": {"type": "mesh", "file": mesh}},
            {"name": "post", "label": "post", "fixed": true,
             "pose": {"position": [-0.2, -0.15, 0.77]},
             "geometry": {"type": "cylinder", "radius": 0.01, "length": 0.1}},
            {"name": "knob", "label": "knob", "fixed": true,
             "pose": {"position": [-0.2, 0.15, 0.74]},
             "geometry": {"type": "sphere", "radius": 0.02}},
            {"name": "rail", "label": "rail", "fixed": true,
             "pose": {"position": [0.0, -0.18, 0.73], "rpy_deg": [0.0, 90.0, 0.0]},
             "geometry": {"type": "capsule", "radius": 0.01, "length": 0.2}},
            {"name": "block", "label": "block", "fixed": false, "mass": 0.2,
             "pose": {"position": [0.1, -0.1, 0.7451]},
             "geometry": {"type": "box", "size": [0.05, 0.05, 0.05]}}
        ],
        "target": {
            "name": "bottle", "label": "bottle", "mass": 0.3,
            "geometry": {"type": "box", "size": [0.04, 0.04, 0.14]},
            "orientations": [{"name": "upright", "quaternion": [1.0, 0.0, 0.0, 0.0]}]
        },
        "candidates": {"grid": {"min": [-0.3, -0.05, 0.78], "max": [0.3, 0.05, 0.78], "spacing": 0.05}},
        "params": {"seed": 7, "samples": 3}
    })
    .to_string()
}

struct Fixture {
    dir: tempfile::TempDir,
    scene_file: PathBuf,
    run: VerifyRun,
}

fn fixture() -> Fixture {
    let dir = tempfile::tempdir().expect("tempdir");
    let mesh = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/meshes/plate.obj");
    let scene_file = dir.path().join("scene.json");
    std::fs::write(&scene_file, scene_json(&mesh)).expect("write scene");
    let src = spots_core::load_scene(&scene_file).expect("scene loads");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("pool");
    let backend = spots_physics::backend_by_name("rapier").expect("rapier");
    let run = pool
        .install(|| spots_core::verify(&src, backend.as_ref(), &Default::default(), &|_| {}))
        .expect("verify");
    Fixture {
        dir,
        scene_file,
        run,
    }
}

fn reasoning() -> serde_json::Value {
    serde_json::json!({
        "reasoner": "llm",
        "instruction": "put the bottle away",
        "chosen": "table",
        "rationale": "it is the only surface",
        "ranking": [{"name": "table", "score": 0.9, "rationale": "flat"}],
        "prompt": "Where should the bottle go?",
        "reply": "{\"ranking\": [\"table\"]}",
        "tokens": [12, 5],
        "warnings": [],
        "config": {"model": "tiny", "api_key": "sk-DO-NOT-RECORD"}
    })
}

#[test]
fn recording_reads_back_with_the_runs_values() {
    let f = fixture();
    let r = &f.run.result;
    // The scene really has all three kinds of outcome.
    assert!(r.stats.stable > 0, "{:?}", r.stats);
    assert!(
        r.tested.iter().any(|t| !t.stable && t.start.is_some()),
        "{:?}",
        r.stats.ends
    );
    assert!(
        r.tested.iter().any(|t| t.start.is_none()),
        "{:?}",
        r.stats.ends
    );
    assert!(!r.candidates.is_empty());

    let out = f.dir.path().join("run.mcap");
    let opts = RecordOptions {
        scene_file: Some(f.scene_file.clone()),
        rejected_rollouts: 3,
        reasoning: Some(reasoning()),
        choice: Some(
            serde_json::json!({"index": 1, "source": "candidate", "api_key": "sk-choice-secret"}),
        ),
    };
    let summary = spots_record::record(&f.run, &out, &opts).expect("record");
    let bytes = std::fs::read(&out).expect("read back");
    assert_eq!(summary.bytes, bytes.len() as u64);
    assert_eq!(summary.skipped_parts, 0);

    // Nothing but the scene and the recording is left in the directory (no temp file).
    let mut names: Vec<String> = std::fs::read_dir(f.dir.path())
        .expect("ls")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["run.mcap", "scene.json"]);

    // Schemas and channels.
    let s = mcap::Summary::read(&bytes)
        .expect("summary")
        .expect("has summary");
    let mut topics: BTreeMap<String, (String, String, String)> = BTreeMap::new();
    for ch in s.channels.values() {
        let schema = ch.schema.as_ref().expect("schema");
        topics.insert(
            ch.topic.clone(),
            (
                schema.name.clone(),
                schema.encoding.clone(),
                ch.message_encoding.clone(),
            ),
        );
    }
    let expect = [
        ("/candidates", "foxglove.PointCloud"),
        ("/choice", "foxglove.Log"),
        ("/density", "foxglove.PointCloud"),
        ("/reasoning", "foxglove.Log"),
        ("/result", "foxglove.SceneUpdate"),
        ("/rollouts", "foxglove.FrameTransforms"),
        ("/scene", "foxglove.SceneUpdate"),
    ];
    assert_eq!(topics.len(), expect.len(), "{topics:?}");
    for (topic, schema) in expect {
        let (name, enc, menc) = &topics[topic];
        assert_eq!(
            (name.as_str(), enc.as_str(), menc.as_str()),
            (schema, "protobuf", "protobuf")
        );
    }

    // Which rollouts: every returned candidate, then rejected ones with distinct reasons first.
    let recorded = &summary.rollouts;
    let returned: Vec<usize> = recorded
        .iter()
        .filter(|(_, role)| matches!(role, Role::Returned { .. }))
        .map(|(i, _)| *i)
        .collect();
    assert_eq!(
        returned,
        r.candidates.iter().map(|c| c.index).collect::<Vec<_>>()
    );
    let rejected: Vec<(usize, spots_core::stability::EndReason)> = recorded
        .iter()
        .filter_map(|(i, role)| match role {
            Role::Rejected { end } => Some((*i, *end)),
            Role::Returned { .. } => None,
        })
        .collect();
    assert!(!rejected.is_empty() && rejected.len() <= 3);
    for (i, end) in &rejected {
        assert!(!r.tested[*i].stable && r.tested[*i].start.is_some());
        assert_eq!(r.tested[*i].end, *end);
    }

    // Read every message.
    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    let mut rollout_msgs = Vec::new();
    let mut logs = Vec::new();
    let mut scene = None;
    let mut result = None;
    let mut candidates = None;
    let mut density = None;
    let mut choice = None;
    for m in mcap::MessageStream::new(&bytes).expect("stream") {
        let m = m.expect("message");
        *counts.entry(m.channel.topic.clone()).or_insert(0) += 1;
        let data: &[u8] = &m.data;
        match m.channel.topic.as_str() {
            "/rollouts" => {
                rollout_msgs.push((m.log_time, FrameTransforms::decode(data).expect("tf")))
            }
            "/reasoning" => logs.push(Log::decode(data).expect("log")),
            "/scene" => scene = Some(SceneUpdate::decode(data).expect("scene")),
            "/result" => result = Some(SceneUpdate::decode(data).expect("result")),
            "/candidates" => candidates = Some(PointCloud::decode(data).expect("cloud")),
            "/density" => density = Some(PointCloud::decode(data).expect("cloud")),
            "/choice" => choice = Some(Log::decode(data).expect("choice")),
            t => panic!("unexpected topic {t}"),
        }
    }
    assert_eq!(counts, summary.messages);
    let stats = s.stats.as_ref().expect("stats");
    assert_eq!(stats.message_count, counts.values().sum::<u64>());
    let longest = recorded
        .iter()
        .map(|(i, _)| f.run.rollouts[*i].trajectory.len())
        .max()
        .expect("some rollouts");
    assert_eq!(counts["/rollouts"], longest as u64);
    for t in ["/scene", "/candidates", "/density", "/result"] {
        assert_eq!(counts[t], 1, "{t}");
    }

    // Poses decode to the trajectory values, quaternion [w, x, y, z] -> named fields.
    let mut seen = 0;
    for (k, (log_time, msg)) in rollout_msgs.iter().enumerate() {
        for tf in &msg.transforms {
            let i: usize = tf
                .child_frame_id
                .strip_prefix("rollout/")
                .and_then(|s| s.parse().ok())
                .expect("rollout frame");
            assert_eq!(tf.parent_frame_id, "world");
            let sample = f.run.rollouts[i].trajectory[k];
            let ts = tf.timestamp.expect("stamp");
            assert_eq!(
                u64::from(ts.sec()) * 1_000_000_000 + u64::from(ts.nsec()),
                *log_time
            );
            assert!((f64::from(ts.sec()) + f64::from(ts.nsec()) * 1e-9 - sample.t).abs() < 1e-9);
            let p = tf.translation.expect("translation");
            assert_eq!([p.x, p.y, p.z], sample.pose.position);
            let q = tf.rotation.expect("rotation");
            assert_eq!([q.w, q.x, q.y, q.z], sample.pose.quaternion);
            seen += 1;
        }
        let expected = recorded
            .iter()
            .filter(|(i, _)| f.run.rollouts[*i].trajectory.len() > k)
            .count();
        assert_eq!(msg.transforms.len(), expected);
    }
    let total: usize = recorded
        .iter()
        .map(|(i, _)| f.run.rollouts[*i].trajectory.len())
        .sum();
    assert_eq!(seen, total);

    // The scene: every environment body, and the target in each recorded rollout's frame.
    let scene = scene.expect("scene");
    let ids: Vec<&str> = scene.entities.iter().map(|e| e.id.as_str()).collect();
    for id in [
        "fixed/table",
        "fixed/plate",
        "fixed/post",
        "fixed/knob",
        "fixed/rail",
        "loose/block",
    ] {
        assert!(ids.contains(&id), "{id} missing from {ids:?}");
    }
    let by_id = |id: &str| scene.entities.iter().find(|e| e.id == id).expect("entity");
    assert_eq!(by_id("fixed/table").cubes.len(), 1);
    let plate = by_id("fixed/plate");
    assert_eq!(plate.triangles.len(), 1);
    assert!(plate.triangles[0].indices.len() >= 3 * 20);
    assert_eq!(plate.triangles[0].indices.len() % 3, 0);
    assert_eq!(by_id("fixed/post").cylinders.len(), 1);
    assert_eq!(by_id("fixed/knob").spheres.len(), 1);
    let rail = by_id("fixed/rail");
    assert_eq!((rail.cylinders.len(), rail.spheres.len()), (1, 2));
    // The table top's box is at its world pose, with full (not half) size.
    let cube = by_id("fixed/table").cubes[0];
    let size = cube.size.expect("size");
    assert_eq!([size.x, size.y, size.z], [0.5, 0.4, 0.04]);
    assert!((cube.pose.and_then(|p| p.position).expect("pos").z - 0.7).abs() < 1e-12);
    for (i, _) in recorded {
        let e = by_id(&format!("rollout/{i}"));
        assert_eq!(e.frame_id, format!("rollout/{i}"));
        assert!(e.frame_locked);
        assert_eq!(e.cubes.len(), 1);
    }
    for (i, end) in &rejected {
        let l = by_id(&format!("label/{i}"));
        let name = spots_record::end_name(*end);
        assert!(
            l.texts[0].text.contains(&name),
            "{} lacks {name}",
            l.texts[0].text
        );
    }

    // Candidates: one point per tested candidate, with the verdicts and densities.
    let c = candidates.expect("candidates");
    let field = |cloud: &PointCloud, name: &str| {
        cloud
            .fields
            .iter()
            .find(|f| f.name == name)
            .map(|f| f.offset as usize)
            .unwrap_or_else(|| panic!("no field {name}"))
    };
    let f32_at = |d: &[u8], o: usize| f32::from_le_bytes([d[o], d[o + 1], d[o + 2], d[o + 3]]);
    let stride = c.point_stride as usize;
    assert_eq!(c.data.len(), stride * r.tested.len());
    let (ox, oz, os, od, oe, og) = (
        field(&c, "x"),
        field(&c, "z"),
        field(&c, "stable"),
        field(&c, "density"),
        field(&c, "end"),
        field(&c, "green"),
    );
    for name in ["margin", "reward", "index", "red", "blue", "alpha"] {
        field(&c, name);
    }
    for (k, t) in r.tested.iter().enumerate() {
        let d = &c.data[k * stride..(k + 1) * stride];
        let pos = spots_record::candidate_position(t);
        assert_eq!(f32_at(d, ox), pos[0] as f32);
        assert_eq!(f32_at(d, oz), pos[2] as f32);
        assert_eq!(d[os], u8::from(t.stable));
        assert_eq!(d[oe], spots_record::end_code(t.end));
        assert_eq!(f32_at(d, od), t.density as f32);
        // Stable points are green, the others are not.
        assert_eq!(d[og] > 150, t.stable, "candidate {k}");
    }
    let d = density.expect("density");
    assert_eq!(d.data.len(), d.point_stride as usize * r.stats.stable);

    // The result: one ghost per returned candidate, at its start pose, numbered.
    let result = result.expect("result");
    assert_eq!(result.entities.len(), r.candidates.len());
    for (k, (e, rc)) in result.entities.iter().zip(&r.candidates).enumerate() {
        assert_eq!(e.texts[0].text, format!("#{}", k + 1));
        let p = e.cubes[0].pose.expect("pose");
        let pos = p.position.expect("pos");
        let q = p.orientation.expect("q");
        assert!((pos.x - rc.position[0]).abs() < 1e-9 && (pos.z - rc.position[2]).abs() < 1e-9);
        let dot = q.w * rc.quaternion[0]
            + q.x * rc.quaternion[1]
            + q.y * rc.quaternion[2]
            + q.z * rc.quaternion[3];
        assert!(dot.abs() > 1.0 - 1e-9, "{q:?} vs {:?}", rc.quaternion);
    }

    // Reasoning: logged, without the key.
    assert!(
        logs.iter()
            .any(|l| l.name == "reasoning/chosen" && l.message.contains("table"))
    );
    assert!(logs.iter().any(|l| l.name == "reasoning/prompt"));
    assert!(logs.iter().all(|l| !l.message.contains("sk-DO-NOT-RECORD")));
    assert!(!bytes.windows(16).any(|w| w == b"sk-DO-NOT-RECORD"));
    // The operator's choice: logged on /choice as its JSON, without the key.
    let choice = choice.expect("a /choice message");
    let v: serde_json::Value = serde_json::from_str(&choice.message).expect("choice JSON");
    assert_eq!(v, serde_json::json!({"index": 1, "source": "candidate"}));
    assert!(!bytes.windows(16).any(|w| w == b"sk-choice-secret"));

    // Metadata: version, backend, seed, params, the scene file's hash.
    assert_eq!(s.metadata_indexes.len(), 1);
    let meta = mcap::read::metadata(&bytes, &s.metadata_indexes[0]).expect("metadata");
    assert_eq!(meta.name, "spots");
    let m = &meta.metadata;
    assert_eq!(m["spots_version"], r.spots_version);
    assert_eq!(m["backend"], "rapier");
    assert_eq!(m["seed"], "7");
    let params: serde_json::Value = serde_json::from_str(&m["params"]).expect("params json");
    assert_eq!(params["samples"], 3);
    let hash = sha2::Sha256::digest(std::fs::read(&f.scene_file).expect("scene"));
    let hex: String = hash.iter().map(|b| format!("{b:02x}")).collect();
    assert_eq!(m["scene_sha256"], hex);
}

#[test]
fn without_a_reasoner_the_log_says_so_and_counts_match() {
    let f = fixture();
    let (cursor, summary) = spots_record::write_recording(
        &f.run,
        std::io::Cursor::new(Vec::new()),
        &RecordOptions::default(),
    )
    .expect("record");
    let bytes = cursor.into_inner();
    assert_eq!(summary.messages["/reasoning"], 1);
    let logs: Vec<Log> = mcap::MessageStream::new(&bytes)
        .expect("stream")
        .map(|m| m.expect("message"))
        .filter(|m| m.channel.topic == "/reasoning")
        .map(|m| Log::decode(&m.data[..]).expect("log"))
        .collect();
    assert_eq!(logs.len(), 1);
    assert!(logs[0].message.contains("no reasoner"));
    // Five rejected rollouts by default (the scene has at least that many).
    let rejected = summary
        .rollouts
        .iter()
        .filter(|(_, r)| matches!(r, Role::Rejected { .. }))
        .count();
    let unstable = f
        .run
        .result
        .tested
        .iter()
        .filter(|t| !t.stable && t.start.is_some())
        .count();
    assert_eq!(rejected, unstable.min(5));
}

/// A writer that fails after `left` bytes, like a full disk.
struct Failing {
    inner: std::io::Cursor<Vec<u8>>,
    left: usize,
}

impl std::io::Write for Failing {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if buf.len() > self.left {
            return Err(std::io::Error::other("disk full"));
        }
        self.left -= buf.len();
        self.inner.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl std::io::Seek for Failing {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        self.inner.seek(pos)
    }
}

#[test]
fn write_failures_are_reported_and_leave_no_file() {
    let f = fixture();
    let failing = Failing {
        inner: std::io::Cursor::new(Vec::new()),
        left: 2000,
    };
    let err = spots_record::write_recording(&f.run, failing, &RecordOptions::default())
        .map(|_| ())
        .expect_err("must fail");
    assert!(err.to_string().contains("disk full"), "{err}");

    // A directory that does not exist: an error naming the path, and no file.
    let out = f.dir.path().join("missing").join("run.mcap");
    let err = spots_record::record(&f.run, &out, &RecordOptions::default()).expect_err("no dir");
    assert!(
        matches!(err, RecordError::Io { ref path, .. } if path == &out),
        "{err}"
    );
    assert!(!out.exists());

    // An unreadable scene file is an error too, naming it, and nothing is written.
    let out = f.dir.path().join("run.mcap");
    let opts = RecordOptions {
        scene_file: Some(f.dir.path().join("gone.json")),
        ..RecordOptions::default()
    };
    let err = spots_record::record(&f.run, &out, &opts).expect_err("no scene file");
    assert!(err.to_string().contains("gone.json"), "{err}");
    assert!(!out.exists());
}
