//! Mesh files through `spots_core::mesh` (mesh-loader, ply-rs-bw, gltf) and inline meshes:
//! each format reads, the shipped OBJ meshes read exactly as the earlier reader (tobj) read
//! them, a URDF with a COLLADA mesh loads, and bad inline meshes name their field.

use std::path::{Path, PathBuf};

use glam::DVec3;
use spots_core::geometry::{ConvexShape, MeshCache, convex_parts};
use spots_core::scene::{Geometry, MeshCollision};

/// A box of full size `s` centred at `c`: 8 corners and 12 outward triangles.
fn cuboid(s: [f64; 3], c: [f64; 3]) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let v = (0..8)
        .map(|i| {
            [
                c[0] + if i & 1 == 0 { -0.5 } else { 0.5 } * s[0],
                c[1] + if i & 2 == 0 { -0.5 } else { 0.5 } * s[1],
                c[2] + if i & 4 == 0 { -0.5 } else { 0.5 } * s[2],
            ]
        })
        .collect();
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let t = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    (v, t)
}

fn file_mesh(file: &Path) -> Geometry {
    Geometry::Mesh {
        file: Some(file.to_path_buf()),
        vertices: None,
        faces: None,
        scale: [1.0; 3],
        collision: MeshCollision::ConvexHull,
    }
}

/// The hull points of a one-part body, and the extent of the box they span.
fn hull(g: &Geometry, dir: &Path) -> (Vec<DVec3>, DVec3, DVec3) {
    let parts = convex_parts(g, "g", dir, &mut MeshCache::default()).expect("mesh reads");
    assert_eq!(parts.len(), 1);
    let ConvexShape::Hull { points } = &parts[0].shape else {
        panic!("a hull")
    };
    let lo = points.iter().fold(DVec3::INFINITY, |a, p| a.min(*p));
    let hi = points.iter().fold(DVec3::NEG_INFINITY, |a, p| a.max(*p));
    (points.to_vec(), lo, hi)
}

fn close(a: DVec3, b: [f64; 3]) -> bool {
    (a - DVec3::from_array(b)).abs().max_element() < 1e-6
}

fn write_ply_ascii(p: &Path) {
    let (v, _) = cuboid([0.2, 0.1, 0.05], [0.0; 3]);
    let mut s = String::from(
        "ply\nformat ascii 1.0\ncomment a box\nelement vertex 8\nproperty float x\n\
         property float y\nproperty float z\nelement face 6\n\
         property list uchar int vertex_indices\nend_header\n",
    );
    for x in &v {
        s += &format!("{} {} {}\n", x[0], x[1], x[2]);
    }
    for q in [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ] {
        s += &format!("4 {} {} {} {}\n", q[0], q[1], q[2], q[3]);
    }
    std::fs::write(p, s).expect("write ply");
}

fn write_ply_binary(p: &Path) {
    let (v, t) = cuboid([0.1, 0.1, 0.3], [0.0, 0.0, 0.15]);
    let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 8\nproperty double x\n\
        property double y\nproperty double z\nelement face 12\n\
        property list uchar uint vertex_indices\nend_header\n"
        .to_vec();
    for x in &v {
        for c in x {
            b.extend_from_slice(&c.to_le_bytes());
        }
    }
    for f in &t {
        b.push(3);
        for i in f {
            b.extend_from_slice(&i.to_le_bytes());
        }
    }
    std::fs::write(p, b).expect("write ply");
}

/// The buffer (positions f32, then u16 indices) and the glTF JSON over it, with one node
/// translated by `[0, 0, 0.5]` and the buffer at `uri` (None: the GLB chunk).
fn gltf_parts(uri: Option<String>) -> (String, Vec<u8>) {
    let (v, t) = cuboid([0.1, 0.2, 0.3], [0.0; 3]);
    let mut bin = Vec::new();
    for x in &v {
        for c in x {
            bin.extend_from_slice(&(*c as f32).to_le_bytes());
        }
    }
    let ilen = t.len() * 3 * 2;
    for f in &t {
        for i in f {
            bin.extend_from_slice(&(*i as u16).to_le_bytes());
        }
    }
    let total = bin.len();
    let uri = uri.map(|u| format!(r#","uri":"{u}""#)).unwrap_or_default();
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
"nodes":[{{"mesh":0,"translation":[0,0,0.5]}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],
"buffers":[{{"byteLength":{total}{uri}}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":96}},{{"buffer":0,"byteOffset":96,"byteLength":{ilen}}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":8,"type":"VEC3","min":[-0.05,-0.1,-0.15],"max":[0.05,0.1,0.15]}},
{{"bufferView":1,"componentType":5123,"count":{n},"type":"SCALAR"}}]}}"#,
        n = t.len() * 3
    );
    (json, bin)
}

fn write_glb(p: &Path) {
    let (json, mut bin) = gltf_parts(None);
    let mut j = json.into_bytes();
    while j.len() % 4 != 0 {
        j.push(b' ');
    }
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let total = 12 + 8 + j.len() + 8 + bin.len();
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(j.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    std::fs::write(p, out).expect("write glb");
}

/// A COLLADA box of `size`, in units of `unit` metres.
fn dae_text(size: [f64; 3], unit: f64) -> String {
    let (v, t) = cuboid(size, [0.0; 3]);
    let pos: Vec<String> = v.iter().flatten().map(|x| x.to_string()).collect();
    let idx: Vec<String> = t.iter().flatten().map(|x| x.to_string()).collect();
    format!(
        r##"<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="u" meter="{unit}"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries>
    <geometry id="box" name="box"><mesh>
      <source id="box-pos"><float_array id="box-pos-array" count="24">{p}</float_array>
        <technique_common><accessor source="#box-pos-array" count="8" stride="3">
          <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
        </accessor></technique_common></source>
      <vertices id="box-vtx"><input semantic="POSITION" source="#box-pos"/></vertices>
      <triangles count="12"><input semantic="VERTEX" source="#box-vtx" offset="0"/><p>{i}</p></triangles>
    </mesh></geometry>
  </library_geometries>
  <library_visual_scenes><visual_scene id="scene"><node id="n" name="n">
    <instance_geometry url="#box"/></node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>"##,
        p = pos.join(" "),
        i = idx.join(" ")
    )
}

#[test]
fn every_format_reads() {
    let d = tempfile::tempdir().expect("tempdir");
    let dir = d.path();

    write_ply_ascii(&dir.join("a.ply"));
    let (pts, lo, hi) = hull(&file_mesh(Path::new("a.ply")), dir);
    assert_eq!(pts.len(), 8, "quads split, corners welded");
    assert!(close(lo, [-0.1, -0.05, -0.025]) && close(hi, [0.1, 0.05, 0.025]));

    write_ply_binary(&dir.join("b.PLY"));
    let (_, lo, hi) = hull(&file_mesh(Path::new("b.PLY")), dir);
    assert!(close(lo, [-0.05, -0.05, 0.0]) && close(hi, [0.05, 0.05, 0.3]));

    write_glb(&dir.join("c.glb"));
    let (pts, lo, hi) = hull(&file_mesh(Path::new("c.glb")), dir);
    assert_eq!(pts.len(), 8);
    // The node's translation applies.
    assert!(close(lo, [-0.05, -0.1, 0.35]) && close(hi, [0.05, 0.1, 0.65]));

    // .gltf with its buffer beside it, and with the buffer as a data URI.
    let (json, bin) = gltf_parts(Some("c.bin".into()));
    std::fs::write(dir.join("c.bin"), &bin).expect("bin");
    std::fs::write(dir.join("c.gltf"), json).expect("gltf");
    let (_, lo, _) = hull(&file_mesh(Path::new("c.gltf")), dir);
    assert!(close(lo, [-0.05, -0.1, 0.35]));
    use base64::Engine;
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&bin)
    );
    let (json, _) = gltf_parts(Some(uri));
    std::fs::write(dir.join("d.gltf"), json).expect("gltf");
    let (_, _, hi) = hull(&file_mesh(Path::new("d.gltf")), dir);
    assert!(close(hi, [0.05, 0.1, 0.65]));

    // COLLADA in centimetres: <unit meter="0.01"> applies.
    std::fs::write(dir.join("e.dae"), dae_text([10.0, 20.0, 4.0], 0.01)).expect("dae");
    let (pts, lo, hi) = hull(&file_mesh(Path::new("e.dae")), dir);
    assert_eq!(pts.len(), 8);
    assert!(
        close(lo, [-0.05, -0.1, -0.02]) && close(hi, [0.05, 0.1, 0.02]),
        "{lo} {hi}"
    );

    // A glTF buffer outside the file's folder is not read.
    let (json, _) = gltf_parts(Some("../c.bin".into()));
    std::fs::write(dir.join("f.gltf"), json).expect("gltf");
    let e = convex_parts(
        &file_mesh(Path::new("f.gltf")),
        "objects[3].geometry",
        dir,
        &mut MeshCache::default(),
    )
    .expect_err("outside");
    assert_eq!(e.field, "objects[3].geometry.file");
    assert!(
        e.message.contains("f.gltf") && e.message.contains("no `..`"),
        "{}",
        e.message
    );

    // A malformed file names itself and its format.
    std::fs::write(
        dir.join("g.ply"),
        "ply\nformat ascii 1.0\nelement vertex 1\n",
    )
    .expect("ply");
    let e = convex_parts(
        &file_mesh(Path::new("g.ply")),
        "target.geometry",
        dir,
        &mut MeshCache::default(),
    )
    .expect_err("malformed");
    assert_eq!(e.field, "target.geometry.file");
    assert!(
        e.message.contains("g.ply: cannot read PLY"),
        "{}",
        e.message
    );
}

/// What the earlier reader (tobj with one index, triangulated; materials never read) gave.
fn tobj_read(path: &Path) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let f = std::fs::File::open(path).expect("open");
    let (models, _) = tobj::load_obj_buf(
        &mut std::io::BufReader::new(f),
        &tobj::GPU_LOAD_OPTIONS,
        |_| Err(tobj::LoadError::OpenFileFailed),
    )
    .expect("tobj");
    let mut verts = Vec::new();
    let mut tris = Vec::new();
    for m in models {
        let base = verts.len() as u32;
        verts.extend(
            m.mesh
                .positions
                .chunks_exact(3)
                .map(|p| DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]))),
        );
        tris.extend(
            m.mesh
                .indices
                .chunks_exact(3)
                .map(|t| [base + t[0], base + t[1], base + t[2]]),
        );
    }
    (verts, tris)
}

fn files_under(dir: &Path, ext: &str, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("read_dir").flatten() {
        let p = e.path();
        if p.is_dir() {
            files_under(&p, ext, out);
        } else if p.extension().is_some_and(|e| e == ext) {
            out.push(p);
        }
    }
}

#[test]
fn shipped_meshes_read_exactly_as_before() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut objs = Vec::new();
    files_under(&root.join("assets"), "obj", &mut objs);
    files_under(&root.join("tests"), "obj", &mut objs);
    assert!(objs.len() >= 16, "{objs:?}");
    for p in &objs {
        let new = spots_core::mesh::read_file(p).expect("reads");
        let old = tobj_read(p);
        assert_eq!(new, old, "{}", p.display());
    }
    // STL, as stl_io indexed it: bit-identical vertices merged in order of first use.
    let d = tempfile::tempdir().expect("tempdir");
    let (v, t) = cuboid([0.3, 0.2, 0.1], [0.0, 0.0, 0.05]);
    let mut s = String::from("solid b\n");
    for f in &t {
        s += " facet normal 0 0 0\n  outer loop\n";
        for i in f {
            let x = v[*i as usize];
            s += &format!(
                "   vertex {} {} {}\n",
                x[0] as f32, x[1] as f32, x[2] as f32
            );
        }
        s += "  endloop\n endfacet\n";
    }
    s += "endsolid b\n";
    let p = d.path().join("b.stl");
    std::fs::write(&p, &s).expect("stl");
    let new = spots_core::mesh::read_file(&p).expect("reads");
    let old = stl_io::read_stl(&mut std::fs::File::open(&p).expect("open")).expect("stl_io");
    let old_v: Vec<DVec3> = old
        .vertices
        .iter()
        .map(|v| DVec3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2])))
        .collect();
    let old_t: Vec<[u32; 3]> = old
        .faces
        .iter()
        .map(|f| f.vertices.map(|i| i as u32))
        .collect();
    assert_eq!(new, (old_v, old_t));
}

#[test]
fn a_urdf_with_a_collada_mesh_loads() {
    let d = tempfile::tempdir().expect("tempdir");
    let pkg = d.path().join("shelf_description");
    std::fs::create_dir_all(pkg.join("meshes")).expect("mkdir");
    std::fs::create_dir_all(pkg.join("urdf")).expect("mkdir");
    std::fs::write(
        pkg.join("package.xml"),
        "<package><name>shelf_description</name></package>",
    )
    .expect("xml");
    // Millimetres in the file, scaled by the URDF.
    std::fs::write(
        pkg.join("meshes/board.dae"),
        dae_text([400.0, 300.0, 20.0], 1.0),
    )
    .expect("dae");
    std::fs::write(
        pkg.join("urdf/shelf.urdf"),
        r#"<robot name="shelf"><link name="board"><collision><origin xyz="0 0 0.5"/>
<geometry><mesh filename="package://shelf_description/meshes/board.dae" scale="0.001 0.001 0.001"/></geometry>
</collision></link></robot>"#,
    )
    .expect("urdf");
    let g = Geometry::Urdf {
        file: pkg.join("urdf/shelf.urdf"),
        package_dirs: vec![],
        joint_positions: Default::default(),
    };
    let parts = convex_parts(&g, "g", Path::new("."), &mut MeshCache::default()).expect("urdf");
    assert_eq!(parts.len(), 1);
    let pts = parts[0].sample_points();
    let lo = pts.iter().fold(DVec3::INFINITY, |a, p| a.min(*p));
    let hi = pts.iter().fold(DVec3::NEG_INFINITY, |a, p| a.max(*p));
    assert!(
        close(lo, [-0.2, -0.15, 0.49]) && close(hi, [0.2, 0.15, 0.51]),
        "{lo} {hi}"
    );
}

/// Loads a scene whose target is `geometry` (JSON) and returns the error's field and message.
fn target_error(geometry: &str) -> (String, String) {
    let text = format!(
        r#"{{"version": 1, "objects": [{{"name": "floor", "geometry": {{"type": "box", "size": [1, 1, 0.1]}}}}],
"target": {{"geometry": {geometry}, "orientations": [{{}}]}},
"candidates": {{"points": [[0, 0, 0.05]]}}}}"#
    );
    let d = tempfile::tempdir().expect("tempdir");
    let p = d.path().join("s.json");
    std::fs::write(&p, text).expect("write");
    let e = spots_core::load::load_scene(&p)
        .and_then(|src| spots_core::prepare::PreparedScene::new(&src).map(|_| ()))
        .expect_err("bad inline mesh");
    (e.field, e.message)
}

#[test]
fn inline_meshes_load_and_bad_ones_name_their_field() {
    let (v, t) = cuboid([0.1, 0.1, 0.1], [0.0; 3]);
    let g = Geometry::Mesh {
        file: None,
        vertices: Some(v.clone()),
        faces: Some(t.clone()),
        scale: [2.0, 1.0, 1.0],
        collision: MeshCollision::ConvexHull,
    };
    let (pts, lo, hi) = hull(&g, Path::new("."));
    assert_eq!(pts.len(), 8);
    assert!(close(lo, [-0.1, -0.05, -0.05]) && close(hi, [0.1, 0.05, 0.05]));

    let js = |v: &[[f64; 3]], t: &[[u32; 3]]| {
        format!(
            r#"{{"type": "mesh", "vertices": {}, "faces": {}}}"#,
            serde_json::to_string(v).expect("json"),
            serde_json::to_string(t).expect("json")
        )
    };
    let mut bad_t = t.clone();
    bad_t[5][2] = 8;
    let (f, m) = target_error(&js(&v, &bad_t));
    assert_eq!(f, "target.geometry.faces[5][2]");
    assert!(m.contains("index 8") && m.contains("8 vertices"), "{m}");

    let mut bad_t = t.clone();
    bad_t[3] = [1, 1, 2];
    let (f, m) = target_error(&js(&v, &bad_t));
    assert_eq!(f, "target.geometry.faces[3]");
    assert!(m.contains("repeats a vertex"), "{m}");

    let mut bad_v = v.clone();
    bad_v[2][1] = 2e4;
    let (f, _) = target_error(&js(&bad_v, &t));
    assert_eq!(f, "target.geometry.vertices[2][1]");

    let (f, m) = target_error(&js(&v[..3], &t[..1]));
    assert_eq!(f, "target.geometry.vertices");
    assert!(m.contains("at least 4"), "{m}");

    // Flat: every vertex on z = 0.
    let flat: Vec<[f64; 3]> = v.iter().map(|p| [p[0], p[1], 0.0]).collect();
    let (f, m) = target_error(&js(&flat, &t));
    assert_eq!(f, "target.geometry.vertices");
    assert!(m.contains("degenerate"), "{m}");

    let (f, m) = target_error(&format!(
        r#"{{"type": "mesh", "file": "x.obj", "vertices": {}, "faces": {}}}"#,
        serde_json::to_string(&v).expect("json"),
        serde_json::to_string(&t).expect("json")
    ));
    assert_eq!(f, "target.geometry.file");
    assert!(m.contains("not both"), "{m}");

    let (f, _) = target_error(&format!(
        r#"{{"type": "mesh", "vertices": {}}}"#,
        serde_json::to_string(&v).expect("json")
    ));
    assert_eq!(f, "target.geometry.faces");

    // A negative index is refused by the typed parse, naming the index itself.
    let (f, m) = target_error(
        r#"{"type": "mesh", "vertices": [[0,0,0],[1,0,0],[0,1,0],[0,0,1]], "faces": [[0,1,-2]]}"#,
    );
    assert_eq!(f, "target.geometry.faces[0][2]");
    assert!(m.contains("-2"), "{m}");
}
