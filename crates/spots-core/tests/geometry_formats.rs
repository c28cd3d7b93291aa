//! Mesh (OBJ, STL, VHACD decomposition) and URDF geometry become the convex parts the
//! backends share.

use std::path::Path;

use spots_core::geometry::{ConvexShape, MeshCache, convex_parts};
use spots_core::scene::{Geometry, MeshCollision};

/// A U-shaped channel (non-convex): floor plus two walls, as one closed mesh of 3 boxes.
fn write_u_obj(dir: &Path) -> std::path::PathBuf {
    let boxes = [
        ([-0.1, -0.05, 0.0], [0.1, 0.05, 0.02]),
        ([-0.1, -0.05, 0.02], [-0.08, 0.05, 0.1]),
        ([0.08, -0.05, 0.02], [0.1, 0.05, 0.1]),
    ];
    let mut s = String::new();
    for (b, (lo, hi)) in boxes.iter().enumerate() {
        for i in 0..8 {
            let x = if i & 1 == 0 { lo[0] } else { hi[0] };
            let y = if i & 2 == 0 { lo[1] } else { hi[1] };
            let z = if i & 4 == 0 { lo[2] } else { hi[2] };
            s += &format!("v {x} {y} {z}\n");
        }
        let o = b * 8 + 1;
        for f in [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ] {
            s += &format!("f {} {} {} {}\n", o + f[0], o + f[1], o + f[2], o + f[3]);
        }
    }
    let p = dir.join("u.obj");
    std::fs::write(&p, s).expect("write obj");
    p
}

#[test]
fn obj_hull_and_vhacd_decomposition() {
    let d = tempfile::tempdir().expect("tempdir");
    write_u_obj(d.path());
    let mut cache = MeshCache::default();
    let hull = Geometry::Mesh {
        file: Some("u.obj".into()),
        vertices: None,
        faces: None,
        scale: [1.0; 3],
        collision: MeshCollision::ConvexHull,
    };
    let parts = convex_parts(&hull, "g", d.path(), &mut cache).expect("hull");
    assert_eq!(parts.len(), 1);
    let dec = Geometry::Mesh {
        file: Some("u.obj".into()),
        vertices: None,
        faces: None,
        scale: [2.0, 2.0, 2.0],
        collision: MeshCollision::Decompose {
            resolution: 64,
            concavity: 0.01,
            max_parts: 16,
        },
    };
    let parts = convex_parts(&dec, "g", d.path(), &mut cache).expect("decompose");
    assert!(
        parts.len() >= 3,
        "a U splits into at least 3 convex parts, got {}",
        parts.len()
    );
    // The scale applies: the parts span 0.4 m in x.
    let xs: Vec<f64> = parts
        .iter()
        .flat_map(|p| p.sample_points())
        .map(|p| p.x)
        .collect();
    let span =
        xs.iter().cloned().fold(f64::MIN, f64::max) - xs.iter().cloned().fold(f64::MAX, f64::min);
    assert!((span - 0.4).abs() < 0.02, "span {span}");
}

#[test]
fn stl_is_read() {
    let d = tempfile::tempdir().expect("tempdir");
    let stl = "solid t\n\
        facet normal 0 0 -1\n outer loop\n vertex 0 0 0\n vertex 0 1 0\n vertex 1 0 0\n endloop\n endfacet\n\
        facet normal 0 -1 0\n outer loop\n vertex 0 0 0\n vertex 1 0 0\n vertex 0 0 1\n endloop\n endfacet\n\
        facet normal -1 0 0\n outer loop\n vertex 0 0 0\n vertex 0 0 1\n vertex 0 1 0\n endloop\n endfacet\n\
        facet normal 1 1 1\n outer loop\n vertex 1 0 0\n vertex 0 1 0\n vertex 0 0 1\n endloop\n endfacet\n\
        endsolid t\n";
    std::fs::write(d.path().join("t.stl"), stl).expect("write");
    let g = Geometry::Mesh {
        file: Some("t.stl".into()),
        vertices: None,
        faces: None,
        scale: [0.1; 3],
        collision: MeshCollision::ConvexHull,
    };
    let parts = convex_parts(&g, "g", d.path(), &mut MeshCache::default()).expect("stl");
    let ConvexShape::Hull { points } = &parts[0].shape else {
        panic!("expected a hull")
    };
    assert_eq!(points.len(), 4);
    assert!(points.iter().all(|p| p.max_element() <= 0.1 + 1e-9));
}

#[test]
fn urdf_collision_geometry_follows_joint_origins() {
    let d = tempfile::tempdir().expect("tempdir");
    let urdf = r#"<?xml version="1.0"?>
<robot name="stand">
  <link name="base">
    <collision><origin xyz="0 0 0.01"/><geometry><box size="0.2 0.2 0.02"/></geometry></collision>
  </link>
  <link name="post">
    <collision><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.01" length="0.2"/></geometry></collision>
  </link>
  <joint name="fix" type="fixed">
    <parent link="base"/><child link="post"/><origin xyz="0.05 0 0.02" rpy="0 0 0"/>
  </joint>
</robot>"#;
    std::fs::write(d.path().join("stand.urdf"), urdf).expect("write");
    let g = Geometry::Urdf {
        file: "stand.urdf".into(),
        package_dirs: vec![],
        joint_positions: Default::default(),
    };
    let parts = convex_parts(&g, "g", d.path(), &mut MeshCache::default()).expect("urdf");
    assert_eq!(parts.len(), 2);
    let post = &parts[1];
    assert!(matches!(post.shape, ConvexShape::Cylinder { .. }));
    assert!((post.pose.position.x - 0.05).abs() < 1e-9);
    assert!((post.pose.position.z - 0.12).abs() < 1e-9);
}

#[test]
fn missing_urdf_mesh_names_the_field() {
    let d = tempfile::tempdir().expect("tempdir");
    let urdf = r#"<robot name="r"><link name="a"><collision><geometry><mesh filename="package://r/meshes/none.stl"/></geometry></collision></link></robot>"#;
    std::fs::write(d.path().join("r.urdf"), urdf).expect("write");
    let g = Geometry::Urdf {
        file: "r.urdf".into(),
        package_dirs: vec![],
        joint_positions: Default::default(),
    };
    let e = convex_parts(
        &g,
        "objects[0].geometry",
        d.path(),
        &mut MeshCache::default(),
    )
    .expect_err("missing mesh");
    assert_eq!(e.field, "objects[0].geometry.file");
    assert!(e.message.contains("meshes/none.stl"), "{}", e.message);
}

fn assets() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets")
}

fn urdf(file: &Path, dirs: &[&Path], joints: &[(&str, f64)]) -> Geometry {
    Geometry::Urdf {
        file: file.to_path_buf(),
        package_dirs: dirs.iter().map(|d| d.to_path_buf()).collect(),
        joint_positions: joints.iter().map(|(n, v)| (n.to_string(), *v)).collect(),
    }
}

/// The part whose centre is nearest `p` (world frame of the URDF's root link).
fn nearest(parts: &[spots_core::geometry::ConvexPart], p: [f64; 3]) -> f64 {
    parts
        .iter()
        .map(|c| {
            let d = c.pose.position - glam::DVec3::from_array(p);
            d.length()
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn a_ros_package_resolves_from_the_folders_above_its_urdf_and_joints_place_links() {
    let cab = assets().join("urdf/cabinet_description/urdf/cabinet.urdf");
    let closed = convex_parts(
        &urdf(&cab, &[], &[]),
        "g",
        Path::new("."),
        &mut MeshCache::default(),
    )
    .expect("package:// meshes found in the package above urdf/");
    // carcass 5, two shelves, drawer 5; the top and the shelves are package:// meshes.
    assert_eq!(closed.len(), 12);
    let hulls = closed
        .iter()
        .filter(|c| matches!(c.shape, ConvexShape::Hull { .. }))
        .count();
    assert_eq!(hulls, 3);
    // The drawer's front panel: at y = -0.20 closed, 0.25 m further out along -y open.
    assert!(nearest(&closed, [0.0, -0.20, 0.15]) < 1e-9);
    let open = convex_parts(
        &urdf(&cab, &[], &[("drawer_slide", 0.25)]),
        "g",
        Path::new("."),
        &mut MeshCache::default(),
    )
    .expect("open drawer");
    assert!(nearest(&open, [0.0, -0.45, 0.15]) < 1e-9);
    assert!(nearest(&open, [0.0, -0.20, 0.15]) > 0.1, "the panel moved");
    // Fixed joints still place the shelves.
    assert!(nearest(&open, [0.0, -0.01, 0.30]) < 1e-9);
}

#[test]
fn package_dirs_find_a_package_by_folder_or_by_package_xml() {
    let d = tempfile::tempdir().expect("tempdir");
    let text = std::fs::read_to_string(assets().join("urdf/cabinet_description/urdf/cabinet.urdf"))
        .expect("urdf");
    // The URDF alone, far from its package.
    std::fs::write(d.path().join("cabinet.urdf"), &text).expect("write");
    let alone = d.path().join("cabinet.urdf");
    let e = convex_parts(
        &urdf(&alone, &[], &[]),
        "objects[1].geometry",
        Path::new("."),
        &mut MeshCache::default(),
    )
    .expect_err("no package");
    assert_eq!(e.field, "objects[1].geometry.file");
    assert!(
        e.message
            .contains("package://cabinet_description/meshes/board.obj"),
        "{}",
        e.message
    );
    assert!(e.message.contains("tried"), "{}", e.message);
    assert!(e.message.contains("ROS_PACKAGE_PATH"), "{}", e.message);

    // A folder that holds the package as NAME/.
    let urdf_dir = assets().join("urdf");
    convex_parts(
        &urdf(&alone, &[&urdf_dir], &[]),
        "g",
        Path::new("."),
        &mut MeshCache::default(),
    )
    .expect("found as package_dirs[0]/cabinet_description");

    // A copy of the package under another folder name, known by its package.xml.
    let copy = d.path().join("checkout_of_the_cabinet");
    std::fs::create_dir_all(copy.join("meshes")).expect("mkdir");
    let pkg = assets().join("urdf/cabinet_description");
    std::fs::copy(pkg.join("package.xml"), copy.join("package.xml")).expect("copy");
    std::fs::copy(pkg.join("meshes/board.obj"), copy.join("meshes/board.obj")).expect("copy");
    convex_parts(
        &urdf(&alone, &[&copy], &[]),
        "g",
        Path::new("."),
        &mut MeshCache::default(),
    )
    .expect("found by package.xml");

    // Every place tried is named.
    let e = convex_parts(
        &urdf(&alone, &[d.path()], &[]),
        "g",
        Path::new("."),
        &mut MeshCache::default(),
    )
    .expect_err("not there");
    let want = d.path().join("cabinet_description/meshes/board.obj");
    assert!(
        e.message.contains(&want.display().to_string()),
        "{}",
        e.message
    );
}

#[test]
fn joint_positions_are_checked_against_the_urdf() {
    let cab = assets().join("urdf/cabinet_description/urdf/cabinet.urdf");
    let err = |joints: &[(&str, f64)]| {
        convex_parts(
            &urdf(&cab, &[], joints),
            "objects[1].geometry",
            Path::new("."),
            &mut MeshCache::default(),
        )
        .expect_err("bad joint value")
    };
    let e = err(&[("drawer", 0.1)]);
    assert_eq!(e.field, "objects[1].geometry.joint_positions.drawer");
    assert!(
        e.message.contains("drawer_slide"),
        "names the moving joints: {}",
        e.message
    );
    let e = err(&[("shelf_lower_fixed", 0.1)]);
    assert!(e.message.contains("fixed"), "{}", e.message);
    let e = err(&[("drawer_slide", 0.5)]);
    assert_eq!(e.field, "objects[1].geometry.joint_positions.drawer_slide");
    assert!(e.message.contains("[0, 0.3]"), "{}", e.message);
}

#[test]
fn a_revolute_joint_turns_its_child_about_its_axis() {
    let d = tempfile::tempdir().expect("tempdir");
    let text = r#"<robot name="door"><link name="frame"><collision><geometry><box size="0.02 0.02 0.02"/></geometry></collision></link>
<link name="leaf"><collision><origin xyz="0.2 0 0"/><geometry><box size="0.4 0.02 0.6"/></geometry></collision></link>
<joint name="hinge" type="revolute"><parent link="frame"/><child link="leaf"/><origin xyz="0 0 0.5"/><axis xyz="0 0 1"/>
<limit lower="-1.6" upper="1.6" effort="1" velocity="1"/></joint></robot>"#;
    std::fs::write(d.path().join("door.urdf"), text).expect("write");
    let g = urdf(
        Path::new("door.urdf"),
        &[],
        &[("hinge", std::f64::consts::FRAC_PI_2)],
    );
    let parts = convex_parts(&g, "g", d.path(), &mut MeshCache::default()).expect("door");
    // The leaf's centre, 0.2 m along x from the hinge, turned 90° about z: along +y.
    assert!(nearest(&parts, [0.0, 0.2, 0.5]) < 1e-9);
}
