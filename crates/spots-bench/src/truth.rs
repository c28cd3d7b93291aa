//! The physics-truth suite: seeded scenes whose verdict follows from statics, not from a
//! simulator, so that every engine is checked against the answer rather than against the
//! other engine.
//!
//! Each case is a small scene with one candidate point and an expected verdict (`stays` or
//! `falls`). Every family is parametrized and sampled well away from its boundary: cases
//! within [`COM_MARGIN`] of the centre-of-mass boundary or [`SLOPE_MARGIN_DEG`] of the
//! friction boundary are never generated (the draw is repeated instead).
//!
//! | family | scene | truth |
//! |---|---|---|
//! | `ledge` | a box or slab at a ledge's edge | stays iff its centre of mass is over the ledge |
//! | `overhang` | a lying cylinder, capsule or bottle on two rails that end | stays iff its centre of mass is over the rails |
//! | `friction_slope` | a box on a ramp of angle θ, friction μ | stays iff tan θ < μ |
//! | `faceted_mesh` | n-gon prisms and cups (OBJ and STL, n = 8..64) upright on a table, a tray or a shelf | stays |
//! | `stacked_supports` | boards, trays, mats and plates lying on tables and floors, touching or overlapping, a target on top | stays |
//! | `symmetric` | a ball in a square pit narrower than it (stays), a ball on a slope (rolls away), a can spun about its axis (stays) | as said |
//! | `concave_mesh` | a mug (convex decomposition) upright on a flat base, or upside down over a peg | stays |
//!
//! Verdicts come from [`spots_core::verify`] with the scene's default parameters and no
//! reasoner; the candidate is the case's one point. A candidate that cannot be placed counts
//! as a rejection.

use std::fmt::Write as _;
use std::path::Path;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;
use serde_json::{Value, json};
use spots_core::load::SceneSource;
use spots_core::math::{DQuat, DVec3};
use spots_core::physics::PhysicsBackend;
use spots_core::stability::EndReason;

use crate::BenchError;

/// Cases closer than this (m) to the centre-of-mass boundary are not generated.
pub const COM_MARGIN: f64 = 0.01;
/// Cases closer than this (degrees) to the friction boundary `θ = atan μ` are not generated.
pub const SLOPE_MARGIN_DEG: f64 = 3.0;

/// A family of cases.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    /// A box or slab at a ledge's edge.
    Ledge,
    /// A lying cylinder or bottle on rails that end.
    Overhang,
    /// A box on a ramp.
    FrictionSlope,
    /// Faceted prisms and cups from OBJ and STL files.
    FacetedMesh,
    /// Targets on thin fixed supports that lie on other fixed objects.
    StackedSupports,
    /// Spheres and cylinders, whose symmetric rotations do not count.
    Symmetric,
    /// A mug, decomposed into convex parts.
    ConcaveMesh,
}

impl Family {
    /// Every family, in report order.
    pub const ALL: [Family; 7] = [
        Family::Ledge,
        Family::Overhang,
        Family::FrictionSlope,
        Family::FacetedMesh,
        Family::StackedSupports,
        Family::Symmetric,
        Family::ConcaveMesh,
    ];

    /// The family's name as the CLI spells it.
    pub fn name(self) -> &'static str {
        match self {
            Family::Ledge => "ledge",
            Family::Overhang => "overhang",
            Family::FrictionSlope => "friction_slope",
            Family::FacetedMesh => "faceted_mesh",
            Family::StackedSupports => "stacked_supports",
            Family::Symmetric => "symmetric",
            Family::ConcaveMesh => "concave_mesh",
        }
    }

    /// Parses a family name.
    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.name() == s)
    }

    fn id(self) -> u64 {
        self as u64 + 1
    }
}

/// One generated case.
#[derive(Clone, Debug)]
pub struct Case {
    /// Its family.
    pub family: Family,
    /// Index within the family.
    pub index: usize,
    /// What it is, in words (with its parameters).
    pub description: String,
    /// The statics' verdict: true when the target stays.
    pub stays: bool,
    /// The scene (one candidate point).
    pub source: SceneSource,
}

/// A seeded random draw.
struct Draw(ChaCha8Rng);

impl Draw {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.0.random::<f64>()
    }
    fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[self.0.random_range(0..items.len())]
    }
    fn coin(&mut self) -> bool {
        self.0.random::<bool>()
    }
}

fn r6(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

fn v3(p: DVec3) -> Value {
    json!([r6(p.x), r6(p.y), r6(p.z)])
}

fn q4(q: DQuat) -> Value {
    json!([q.w, q.x, q.y, q.z])
}

fn fixed_box(name: &str, label: &str, center: DVec3, rot: DQuat, size: [f64; 3]) -> Value {
    json!({
        "name": name, "label": label, "fixed": true,
        "pose": {"position": v3(center), "quaternion": q4(rot)},
        "geometry": {"type": "box", "size": size.map(r6)},
    })
}

fn fixed(name: &str, label: &str, center: DVec3, geometry: Value) -> Value {
    json!({
        "name": name, "label": label, "fixed": true,
        "pose": {"position": v3(center)},
        "geometry": geometry,
    })
}

/// Mesh files a family writes into the case directory.
struct Meshes<'a> {
    dir: &'a Path,
}

impl Meshes<'_> {
    /// Writes a surface of revolution (n sides) as OBJ or STL, returning its file name.
    fn lathe(
        &self,
        name: &str,
        n: usize,
        profile: &[(f64, f64)],
        stl: bool,
    ) -> Result<String, BenchError> {
        let (verts, tris) = lathe(n, profile);
        self.write(name, &verts, &tris, stl)
    }

    fn write(
        &self,
        name: &str,
        verts: &[DVec3],
        tris: &[[usize; 3]],
        stl: bool,
    ) -> Result<String, BenchError> {
        let file = format!("{name}.{}", if stl { "stl" } else { "obj" });
        let text = if stl {
            stl_text(verts, tris)
        } else {
            obj_text(verts, tris)
        };
        let path = self.dir.join(&file);
        std::fs::write(&path, text).map_err(|source| BenchError::Io { path, source })?;
        Ok(file)
    }
}

/// A closed surface of revolution about z with `n` sides: rings at the profile's `(r, z)`
/// points, closed by a centre vertex on the axis at the first and last profile heights.
fn lathe(n: usize, profile: &[(f64, f64)]) -> (Vec<DVec3>, Vec<[usize; 3]>) {
    let mut v = Vec::new();
    for &(r, z) in profile {
        for k in 0..n {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            v.push(DVec3::new(r * a.cos(), r * a.sin(), z));
        }
    }
    let m = profile.len();
    let first = v.len();
    v.push(DVec3::new(0.0, 0.0, profile[0].1));
    let last = v.len();
    v.push(DVec3::new(0.0, 0.0, profile[m - 1].1));
    let mut t = Vec::new();
    for i in 0..m - 1 {
        for k in 0..n {
            let k2 = (k + 1) % n;
            let (a, b) = (i * n + k, i * n + k2);
            let (c, d) = ((i + 1) * n + k2, (i + 1) * n + k);
            t.push([a, b, c]);
            t.push([a, c, d]);
        }
    }
    for k in 0..n {
        let k2 = (k + 1) % n;
        t.push([first, k2, k]);
        t.push([last, (m - 1) * n + k, (m - 1) * n + k2]);
    }
    (v, t)
}

/// Appends an axis-aligned cuboid's 8 vertices and 12 triangles.
fn cuboid(v: &mut Vec<DVec3>, t: &mut Vec<[usize; 3]>, lo: DVec3, hi: DVec3) {
    let o = v.len();
    for i in 0..8 {
        v.push(DVec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        ));
    }
    for f in [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ] {
        t.push([o + f[0], o + f[1], o + f[2]]);
        t.push([o + f[0], o + f[2], o + f[3]]);
    }
}

fn obj_text(verts: &[DVec3], tris: &[[usize; 3]]) -> String {
    let mut o = String::from("# generated by spots-bench truth\n");
    for p in verts {
        let _ = writeln!(o, "v {:.6} {:.6} {:.6}", p.x, p.y, p.z);
    }
    for f in tris {
        let _ = writeln!(o, "f {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1);
    }
    o
}

fn stl_text(verts: &[DVec3], tris: &[[usize; 3]]) -> String {
    let mut o = String::from("solid spots\n");
    for f in tris {
        let (a, b, c) = (verts[f[0]], verts[f[1]], verts[f[2]]);
        let nrm = (b - a).cross(c - a).normalize_or_zero();
        let _ = writeln!(
            o,
            " facet normal {:.6} {:.6} {:.6}\n  outer loop",
            nrm.x, nrm.y, nrm.z
        );
        for p in [a, b, c] {
            let _ = writeln!(o, "   vertex {:.6} {:.6} {:.6}", p.x, p.y, p.z);
        }
        o.push_str("  endloop\n endfacet\n");
    }
    o.push_str("endsolid spots\n");
    o
}

/// What a family generator returns before it becomes a [`Case`].
struct Gen {
    description: String,
    stays: bool,
    objects: Vec<Value>,
    target: Value,
    point: DVec3,
    params: Value,
}

impl Gen {
    fn new(
        description: String,
        stays: bool,
        objects: Vec<Value>,
        target: Value,
        point: DVec3,
    ) -> Self {
        Self {
            description,
            stays,
            objects,
            target,
            point,
            params: json!({}),
        }
    }
}

fn target(geometry: Value, rot: DQuat) -> Value {
    json!({
        "name": "target", "label": "object",
        "geometry": geometry,
        "orientations": [{"quaternion": q4(rot)}],
    })
}

/// The seed of case `index` of `family` under the run's seed.
pub fn case_seed(seed: u64, family: Family, index: usize) -> u64 {
    crate::scenarios::mix(crate::scenarios::mix(seed ^ (family.id() << 48)) ^ index as u64)
}

/// Generates case `index` of `family`, writing its meshes (if any) into `dir`.
///
/// # Errors
/// A generated scene that fails validation (a generator bug), or a mesh that cannot be written.
pub fn generate(family: Family, index: usize, seed: u64, dir: &Path) -> Result<Case, BenchError> {
    let cseed = case_seed(seed, family, index);
    // A drawn mesh that the geometry stage rejects (parry's convex decomposition fails on a
    // few) is drawn again, from a derived seed; the case stays deterministic.
    let mut last = None;
    for attempt in 0..8u64 {
        let draw_seed = if attempt == 0 {
            cseed
        } else {
            crate::scenarios::mix(cseed ^ attempt)
        };
        let case = draw_case(family, index, cseed, draw_seed, dir)?;
        match spots_core::prepare::PreparedScene::new(&case.source) {
            Ok(_) => return Ok(case),
            Err(e) => last = Some(e),
        }
    }
    Err(BenchError::Generator {
        what: format!("truth case {}_{index}", family.name()),
        message: format!(
            "no drawable scene in 8 attempts: {}",
            last.map_or_else(String::new, |e| e.to_string())
        ),
    })
}

fn draw_case(
    family: Family,
    index: usize,
    cseed: u64,
    draw_seed: u64,
    dir: &Path,
) -> Result<Case, BenchError> {
    let mut d = Draw(ChaCha8Rng::seed_from_u64(draw_seed));
    let meshes = Meshes { dir };
    let tag = format!("{}_{index}", family.name());
    let g = match family {
        Family::Ledge => ledge(&mut d),
        Family::Overhang => overhang(&mut d),
        Family::FrictionSlope => friction_slope(&mut d),
        Family::FacetedMesh => faceted_mesh(&mut d, &meshes, &tag)?,
        Family::StackedSupports => stacked_supports(&mut d, &meshes, &tag)?,
        Family::Symmetric => symmetric(&mut d),
        Family::ConcaveMesh => concave_mesh(&mut d, &meshes, &tag)?,
    };
    let mut params = g.params;
    params["seed"] = json!(cseed);
    let scene = json!({
        "version": 1,
        "objects": g.objects,
        "target": g.target,
        "candidates": {"points": [v3(g.point)]},
        "params": params,
    });
    let what = format!("truth case {tag}");
    let invalid = |e: &dyn std::fmt::Display| BenchError::Generator {
        what: what.clone(),
        message: format!("invalid (generator bug): {e}"),
    };
    let parsed = spots_core::load::parse_scene(&scene.to_string()).map_err(|e| invalid(&e))?;
    let source = spots_core::load::from_scene(parsed, dir).map_err(|e| invalid(&e))?;
    Ok(Case {
        family,
        index,
        description: g.description,
        stays: g.stays,
        source,
    })
}

/// A signed centre-of-mass offset past an edge, at least [`COM_MARGIN`] from it:
/// negative (over the support) or positive (past it), up to `reach` either way.
fn com_offset(d: &mut Draw, reach: f64) -> f64 {
    let x = d.uniform(COM_MARGIN, reach.max(COM_MARGIN * 1.5));
    if d.coin() { x } else { -x }
}

fn ledge(d: &mut Draw) -> Gen {
    let top = d.uniform(0.3, 0.9);
    // The ledge's +x edge is at x = 0.
    let ledge = fixed_box(
        "ledge",
        "ledge",
        DVec3::new(-0.25, 0.0, top - 0.05),
        DQuat::IDENTITY,
        [0.5, 0.5, 0.1],
    );
    let slab = d.coin();
    let a = d.uniform(0.06, 0.18);
    let b = d.uniform(0.05, 0.14);
    let h = if slab {
        d.uniform(0.01, 0.03)
    } else {
        d.uniform(0.04, 0.14)
    };
    // Keep at least 1.5 cm of the footprint on the ledge.
    let off = com_offset(d, a / 2.0 - 0.015);
    let kind = if slab { "slab" } else { "box" };
    Gen::new(
        format!("{kind} {a:.3}x{b:.3}x{h:.3} m, centre of mass {off:+.3} m past the ledge edge"),
        off < 0.0,
        vec![ledge],
        target(
            json!({"type": "box", "size": [r6(a), r6(b), r6(h)]}),
            DQuat::IDENTITY,
        ),
        DVec3::new(off, 0.0, top),
    )
}

fn overhang(d: &mut Draw) -> Gen {
    let top = d.uniform(0.3, 0.9);
    let r = d.uniform(0.02, 0.04);
    let len = d.uniform(0.12, 0.28);
    // Rails along x ending at x = 0, their inner edges `gap` apart (less than the diameter).
    let gap = d.uniform(0.6, 1.4) * r;
    let w = 0.015;
    let rail_len = 0.5;
    let mut objects = Vec::new();
    for (i, s) in [-1.0, 1.0].into_iter().enumerate() {
        objects.push(fixed_box(
            &format!("rail{i}"),
            "rail",
            DVec3::new(-rail_len / 2.0, s * (gap / 2.0 + w / 2.0), top - 0.02),
            DQuat::IDENTITY,
            [rail_len, w, 0.04],
        ));
    }
    // Lying along x: the body's z axis onto world x.
    let lying = DQuat::from_rotation_y(std::f64::consts::FRAC_PI_2);
    let kind = d.pick(&["cylinder", "capsule", "bottle"]);
    let (geometry, com_x, body_len) = match kind {
        "cylinder" => (
            json!({"type": "cylinder", "radius": r6(r), "length": r6(len)}),
            0.0,
            len,
        ),
        "capsule" => (
            json!({"type": "capsule", "radius": r6(r), "length": r6(len - 2.0 * r)}),
            0.0,
            len,
        ),
        _ => {
            // A bottle: a body and a neck of 40 % radius along local +z; its centre of mass
            // (uniform density) lies `zc` towards the neck from the body's centre.
            let body = len * 0.7;
            let neck = len * 0.3;
            let rn = 0.4 * r;
            let vb = r * r * body;
            let vn = rn * rn * neck;
            let zc = vn * (body / 2.0 + neck / 2.0) / (vb + vn);
            (
                json!({"type": "compound", "parts": [
                    {"geometry": {"type": "cylinder", "radius": r6(r), "length": r6(body)}},
                    {"pose": {"position": [0.0, 0.0, r6(body / 2.0 + neck / 2.0)]},
                     "geometry": {"type": "cylinder", "radius": r6(rn), "length": r6(neck)}},
                ]}),
                zc,
                body,
            )
        }
    };
    // The part that rests on the rails must keep 2 cm on them; the neck hangs past.
    let off = com_offset(d, (body_len / 2.0 - com_x - 0.02).min(0.09));
    let mut t = target(geometry, lying);
    if kind == "bottle" {
        t["symmetry"] = json!({"type": "axial", "axis": [0.0, 0.0, 1.0]});
    }
    Gen::new(
        format!(
            "{kind} r {r:.3} m, length {len:.3} m on rails {gap:.3} m apart, centre of mass {off:+.3} m past their end"
        ),
        off < 0.0,
        objects,
        t,
        // The lying body's local z is world +x: its centre of mass is at origin.x + com_x.
        DVec3::new(off - com_x, 0.0, top),
    )
}

fn friction_slope(d: &mut Draw) -> Gen {
    let (theta, mu) = loop {
        let theta = d.uniform(4.0, 40.0);
        let mu = d.uniform(0.15, 1.0);
        if (mu.atan().to_degrees() - theta).abs() >= SLOPE_MARGIN_DEG {
            break (theta, mu);
        }
    };
    let stays = theta.to_radians().tan() < mu;
    // The ramp faces any direction: friction must not depend on it.
    let yaw = d.uniform(0.0, std::f64::consts::TAU);
    let rot = DQuat::from_rotation_z(yaw) * DQuat::from_rotation_y(theta.to_radians());
    let thick = 0.04;
    // The ramp's top face passes through the origin.
    let mut ramp = fixed_box(
        "ramp",
        "ramp",
        rot * DVec3::new(0.0, 0.0, -thick / 2.0),
        rot,
        [0.8, 0.4, thick],
    );
    ramp["friction"] = json!(r6(mu));
    let a = d.uniform(0.06, 0.14);
    let b = d.uniform(0.05, 0.12);
    // Squat enough never to tip: a / h > tan(θ + 10°).
    let h_max = a / (theta + 10.0).to_radians().tan();
    let h = d.uniform(0.015, h_max.clamp(0.02, 0.6 * a));
    let mut t = target(json!({"type": "box", "size": [r6(a), r6(b), r6(h)]}), rot);
    t["friction"] = json!(r6(mu));
    Gen::new(
        format!(
            "box {a:.3}x{b:.3}x{h:.3} m on a {theta:.1} deg ramp facing {:.0} deg, mu {mu:.3} (atan mu = {:.1} deg)",
            yaw.to_degrees(),
            mu.atan().to_degrees()
        ),
        stays,
        vec![ramp],
        t,
        DVec3::ZERO,
    )
}

/// A 1 x 0.8 m table top, 4 cm thick, its top face at `top`.
fn table(top: f64) -> Value {
    fixed_box(
        "table",
        "table",
        DVec3::new(0.0, 0.0, top - 0.02),
        DQuat::IDENTITY,
        [1.0, 0.8, 0.04],
    )
}

/// A table (and what lies on it) for a target of height `target_h` to stand on: the
/// objects, the height of the surface and the surface in words.
fn surface(d: &mut Draw, target_h: f64) -> (Vec<Value>, f64, String) {
    let table_top = d.uniform(0.4, 0.9);
    let table = table(table_top);
    match d.pick(&[0, 1, 2]) {
        0 => (vec![table], table_top, "a table".into()),
        1 => {
            let t = d.uniform(0.008, 0.02);
            let tray = fixed_box(
                "tray",
                "tray",
                DVec3::new(0.02, -0.01, table_top + t / 2.0),
                DQuat::from_rotation_z(d.uniform(-0.3, 0.3)),
                [0.4, 0.3, t],
            );
            (
                vec![table, tray],
                table_top + t,
                format!("a {t:.3} m tray on a table"),
            )
        }
        _ => {
            // A shelf: a board with another board above, the headroom above the target from
            // 1.5 cm (less than the placement lift) to 8 cm.
            let headroom = d.uniform(0.015, 0.08);
            let upper = table_top + target_h + headroom;
            let board = fixed_box(
                "upper_board",
                "shelf board",
                DVec3::new(0.0, 0.0, upper + 0.01),
                DQuat::IDENTITY,
                [1.0, 0.8, 0.02],
            );
            (
                vec![table, board],
                table_top,
                format!("a shelf with {headroom:.3} m of headroom"),
            )
        }
    }
}

/// A cup's profile: wider at the top, 4 mm walls, a 6 mm base, origin at the bottom centre.
fn cup_profile(r: f64, h: f64) -> Vec<(f64, f64)> {
    let rt = r * 1.15;
    vec![(r, 0.0), (rt, h), (rt - 0.004, h), (r - 0.004, 0.006)]
}

fn faceted_mesh(d: &mut Draw, m: &Meshes<'_>, tag: &str) -> Result<Gen, BenchError> {
    let n = d.pick(&[8, 12, 16, 24, 32, 48, 64]);
    let r = d.uniform(0.025, 0.05);
    let h = d.uniform(0.05, 0.15);
    let stl = d.coin();
    let cup = d.coin();
    let profile = if cup {
        cup_profile(r, h)
    } else {
        vec![(r, 0.0), (r, h)]
    };
    let file = m.lathe(tag, n, &profile, stl)?;
    let (objects, z, what) = surface(d, h);
    let yaw = d.uniform(0.0, std::f64::consts::TAU);
    let kind = if cup { "cup" } else { "prism" };
    Ok(Gen::new(
        format!(
            "{n}-sided {kind} r {r:.3} m, h {h:.3} m ({}) upright on {what}",
            if stl { "STL" } else { "OBJ" }
        ),
        true,
        objects,
        target(
            json!({"type": "mesh", "file": file}),
            DQuat::from_rotation_z(yaw),
        ),
        DVec3::new(d.uniform(-0.05, 0.05), d.uniform(-0.05, 0.05), z),
    ))
}

/// One thin support lying with its bottom at `bottom`: the object and its thickness.
fn thin_support(d: &mut Draw, kind: &str, i: usize, bottom: f64) -> (Value, f64) {
    let name = format!("{kind}{i}");
    let jitter = |d: &mut Draw| DVec3::new(d.uniform(-0.02, 0.02), d.uniform(-0.02, 0.02), 0.0);
    match kind {
        "plate" => {
            let t = d.uniform(0.01, 0.02);
            let r = d.uniform(0.11, 0.16);
            let c = jitter(d) + DVec3::Z * (bottom + t / 2.0);
            let g = json!({"type": "cylinder", "radius": r6(r), "length": r6(t)});
            (fixed(&name, kind, c, g), t)
        }
        _ => {
            let t = if kind == "mat" {
                d.uniform(0.002, 0.005)
            } else {
                d.uniform(0.005, 0.02)
            };
            let s = [d.uniform(0.25, 0.5), d.uniform(0.22, 0.4), t];
            let c = jitter(d) + DVec3::Z * (bottom + t / 2.0);
            let q = DQuat::from_rotation_z(d.uniform(-0.5, 0.5));
            (fixed_box(&name, kind, c, q, s), t)
        }
    }
}

fn stacked_supports(d: &mut Draw, m: &Meshes<'_>, tag: &str) -> Result<Gen, BenchError> {
    let on_floor = d.coin();
    let base_top = if on_floor { 0.0 } else { d.uniform(0.4, 0.9) };
    let base_name = if on_floor { "floor" } else { "table" };
    let mut objects = vec![fixed_box(
        base_name,
        base_name,
        DVec3::new(0.0, 0.0, base_top - 0.05),
        DQuat::IDENTITY,
        [1.2, 1.0, 0.1],
    )];
    // 1 to 3 thin supports stacked, each touching (or sunk up to 1 mm into) the one below.
    let layers = d.pick(&[1, 1, 2, 3]);
    let mut z = base_top;
    let mut what = Vec::new();
    for i in 0..layers {
        let kind = d.pick(&["board", "tray", "mat", "plate"]);
        let sunk = if d.coin() { d.uniform(0.0, 0.001) } else { 0.0 };
        let (obj, t) = thin_support(d, kind, i, z - sunk);
        objects.push(obj);
        what.push(if sunk > 0.0 {
            format!("a {t:.3} m {kind} sunk {sunk:.4} m")
        } else {
            format!("a {t:.3} m {kind}")
        });
        z = z - sunk + t;
    }
    let (geometry, rot, tdesc) = match d.pick(&[0, 1, 2, 3]) {
        0 => {
            let s = [
                d.uniform(0.05, 0.1),
                d.uniform(0.05, 0.1),
                d.uniform(0.015, 0.06),
            ];
            (
                json!({"type": "box", "size": s.map(r6)}),
                DQuat::IDENTITY,
                format!("{:.3}x{:.3}x{:.3} m block", s[0], s[1], s[2]),
            )
        }
        1 => {
            let (r, h) = (d.uniform(0.025, 0.045), d.uniform(0.04, 0.12));
            (
                json!({"type": "cylinder", "radius": r6(r), "length": r6(h)}),
                DQuat::IDENTITY,
                format!("can r {r:.3} h {h:.3}"),
            )
        }
        2 => {
            let n = d.pick(&[12, 24, 32, 48]);
            let (r, h) = (d.uniform(0.025, 0.045), d.uniform(0.04, 0.12));
            let stl = d.coin();
            let file = m.lathe(tag, n, &[(r, 0.0), (r, h)], stl)?;
            (
                json!({"type": "mesh", "file": file}),
                DQuat::IDENTITY,
                format!("{n}-sided prism r {r:.3} h {h:.3}"),
            )
        }
        _ => {
            // An upside-down cup rests on its rim.
            let n = d.pick(&[16, 32]);
            let (r, h) = (d.uniform(0.03, 0.045), d.uniform(0.06, 0.1));
            let file = m.lathe(tag, n, &cup_profile(r, h), false)?;
            (
                json!({"type": "mesh", "file": file,
                       "collision": {"method": "decompose", "resolution": 48}}),
                DQuat::from_rotation_x(std::f64::consts::PI),
                format!("upside-down {n}-sided cup r {r:.3} h {h:.3}"),
            )
        }
    };
    let yaw = DQuat::from_rotation_z(d.uniform(0.0, std::f64::consts::TAU));
    Ok(Gen::new(
        format!("{tdesc} on {} on a {base_name}", what.join(" on ")),
        true,
        objects,
        target(geometry, yaw * rot),
        DVec3::new(d.uniform(-0.04, 0.04), d.uniform(-0.04, 0.04), z),
    ))
}

fn symmetric(d: &mut Draw) -> Gen {
    match d.pick(&[0, 0, 1, 2]) {
        0 => {
            // A ball in a pit: a square hole of side `side` (less than the ball's diameter)
            // in a board, the ball started off-centre on the hole's edge; it rolls in and
            // rests on the four edges, a little lower.
            let r = d.uniform(0.02, 0.045);
            let side = d.uniform(0.9, 1.6) * r;
            let top = d.uniform(0.3, 0.9);
            let (w, t) = (0.3, 0.02);
            let z = top - t / 2.0;
            let strip = |name: &str, c: DVec3, size: [f64; 3]| {
                fixed_box(name, "board", c, DQuat::IDENTITY, size)
            };
            let off_x = side / 2.0 + (w - side) / 4.0;
            let objects = vec![
                strip(
                    "board_px",
                    DVec3::new(off_x, 0.0, z),
                    [(w - side) / 2.0, w, t],
                ),
                strip(
                    "board_nx",
                    DVec3::new(-off_x, 0.0, z),
                    [(w - side) / 2.0, w, t],
                ),
                strip(
                    "board_py",
                    DVec3::new(0.0, off_x, z),
                    [side, (w - side) / 2.0, t],
                ),
                strip(
                    "board_ny",
                    DVec3::new(0.0, -off_x, z),
                    [side, (w - side) / 2.0, t],
                ),
            ];
            // Off-centre by 3 to 10 mm: the rest pose is within about 2 cm of the start,
            // well inside the 3 cm drift limit.
            let a = d.uniform(0.0, std::f64::consts::TAU);
            let off = d.uniform(0.003, 0.01).min(0.3 * side);
            Gen::new(
                format!(
                    "ball r {r:.3} m started {off:.3} m off the centre of a {side:.3} m square pit"
                ),
                true,
                objects,
                target(json!({"type": "sphere", "radius": r6(r)}), DQuat::IDENTITY),
                DVec3::new(off * a.cos(), off * a.sin(), top),
            )
        }
        1 => {
            let theta = d.uniform(5.0, 25.0);
            let rot = DQuat::from_rotation_x(theta.to_radians());
            let r = d.uniform(0.02, 0.05);
            let ramp = fixed_box(
                "ramp",
                "ramp",
                rot * DVec3::new(0.0, 0.0, -0.02),
                rot,
                [1.0, 1.0, 0.04],
            );
            Gen::new(
                format!("ball r {r:.3} m on a {theta:.1} deg slope"),
                false,
                vec![ramp],
                target(json!({"type": "sphere", "radius": r6(r)}), DQuat::IDENTITY),
                DVec3::ZERO,
            )
        }
        _ => {
            // A squat can kicked hard enough to spin about its axis (kicks of up to 3 rad/s),
            // far from its tipping energy.
            let r = d.uniform(0.03, 0.05);
            let h = d.uniform(0.4, 1.0) * r;
            let w = d.uniform(1.5, 3.0);
            let top = d.uniform(0.4, 0.9);
            let table = table(top);
            let mut g = Gen::new(
                format!("can r {r:.3} m, h {h:.3} m spun by kicks of {w:.2} rad/s"),
                true,
                vec![table],
                target(
                    json!({"type": "cylinder", "radius": r6(r), "length": r6(h)}),
                    DQuat::from_rotation_z(d.uniform(0.0, 6.0)),
                ),
                DVec3::new(0.0, 0.0, top),
            );
            g.params = json!({"perturbation": {"angular": r6(w)}});
            g
        }
    }
}

/// A mug: a cup (4 mm walls, 6 mm base) with a handle of three boxes on its side.
fn mug_mesh(r: f64, h: f64) -> (Vec<DVec3>, Vec<[usize; 3]>) {
    let (mut v, mut t) = lathe(32, &[(r, 0.0), (r, h), (r - 0.004, h), (r - 0.004, 0.006)]);
    let hw = 0.006;
    let reach = 0.025;
    let (z0, z1) = (h * 0.2, h * 0.8);
    let (x0, x1) = (r - 0.002, r + reach);
    cuboid(
        &mut v,
        &mut t,
        DVec3::new(x0, -hw, z0),
        DVec3::new(x1, hw, z0 + 0.008),
    );
    cuboid(
        &mut v,
        &mut t,
        DVec3::new(x0, -hw, z1 - 0.008),
        DVec3::new(x1, hw, z1),
    );
    cuboid(
        &mut v,
        &mut t,
        DVec3::new(x1 - 0.008, -hw, z0),
        DVec3::new(x1, hw, z1),
    );
    (v, t)
}

fn concave_mesh(d: &mut Draw, m: &Meshes<'_>, tag: &str) -> Result<Gen, BenchError> {
    let r = d.uniform(0.035, 0.05);
    let h = d.uniform(0.07, 0.11);
    let (v, t) = mug_mesh(r, h);
    let stl = d.coin();
    let file = m.write(tag, &v, &t, stl)?;
    let top = d.uniform(0.4, 0.9);
    let mut objects = vec![fixed_box(
        "base",
        "drainer base",
        DVec3::new(0.0, 0.0, top - 0.01),
        DQuat::IDENTITY,
        [0.5, 0.4, 0.02],
    )];
    let geometry = json!({"type": "mesh", "file": file,
                          "collision": {"method": "decompose", "resolution": 64}});
    let yaw = DQuat::from_rotation_z(d.uniform(0.0, std::f64::consts::TAU));
    if d.coin() {
        Ok(Gen::new(
            format!("mug r {r:.3} m, h {h:.3} m upright on a flat base"),
            true,
            objects,
            target(geometry, yaw),
            DVec3::new(d.uniform(-0.05, 0.05), d.uniform(-0.05, 0.05), top),
        ))
    } else {
        // Upside down over a peg of at most 40 % of the bore's radius (the hull of an arc of
        // the wall, one piece of the decomposition, cuts into the bore by its sagitta, over
        // 1 cm for a quarter of a 5 cm mug) and 1.5 cm below the mug's inner floor: it
        // rests on its rim.
        let pr = d.uniform(0.008, 0.4 * (r - 0.004));
        let ph = d.uniform(0.02, h - 0.006 - 0.015);
        objects.push(fixed(
            "peg",
            "peg",
            DVec3::new(0.0, 0.0, top + ph / 2.0),
            json!({"type": "cylinder", "radius": r6(pr), "length": r6(ph)}),
        ));
        Ok(Gen::new(
            format!("mug r {r:.3} m, h {h:.3} m upside down over a peg r {pr:.3} m, h {ph:.3} m"),
            true,
            objects,
            target(geometry, yaw * DQuat::from_rotation_x(std::f64::consts::PI)),
            DVec3::new(0.0, 0.0, top),
        ))
    }
}

/// One engine's verdict on one case.
#[derive(Clone, Debug, Serialize)]
pub struct CaseVerdict {
    /// The engine.
    pub backend: String,
    /// Its verdict: true when the verifier judged the candidate stable.
    pub stable: bool,
    /// Why its rollout ended.
    pub end: EndReason,
    /// Largest tilt, degrees (modulo the target's symmetry).
    pub max_tilt_deg: f64,
    /// Largest drift, metres.
    pub max_drift: f64,
    /// Linear (m/s) and angular (rad/s) speed at the end.
    pub end_speed: [f64; 2],
}

/// One case with every engine's verdict.
#[derive(Clone, Debug, Serialize)]
pub struct CaseRecord {
    /// Family.
    pub family: Family,
    /// Index within the family.
    pub index: usize,
    /// The case in words.
    pub description: String,
    /// The truth: true when the target stays.
    pub stays: bool,
    /// One verdict per engine, in the run's engine order.
    pub verdicts: Vec<CaseVerdict>,
}

/// Counts for one engine in one family.
#[derive(Clone, Debug, Default, Serialize)]
pub struct EngineScore {
    /// The engine.
    pub backend: String,
    /// Cases.
    pub cases: usize,
    /// Verdicts equal to the truth.
    pub correct: usize,
    /// Judged stable although the truth is that it falls.
    pub false_accepts: usize,
    /// Judged unstable although the truth is that it stays.
    pub false_rejects: usize,
    /// `correct / cases`.
    pub accuracy: f64,
}

/// One family's scores.
#[derive(Clone, Debug, Serialize)]
pub struct FamilyReport {
    /// Family.
    pub family: Family,
    /// Cases.
    pub cases: usize,
    /// Cases whose truth is "stays".
    pub stays: usize,
    /// Per engine.
    pub engines: Vec<EngineScore>,
    /// Fraction of cases on which all engines agree (1 with one engine).
    pub agreement: f64,
}

/// The whole run.
#[derive(Clone, Debug, Serialize)]
pub struct TruthReport {
    /// SPOTS version.
    pub spots_version: String,
    /// Base seed.
    pub seed: u64,
    /// Cases per family.
    pub cases_per_family: usize,
    /// Engines, in order.
    pub backends: Vec<String>,
    /// Wall seconds of the whole run.
    pub wall_seconds: f64,
    /// Per family.
    pub families: Vec<FamilyReport>,
    /// Every case on which some engine is wrong.
    pub wrong: Vec<CaseRecord>,
}

/// Runs `cases` cases of each of `families` on every backend, on the current rayon pool.
/// With `keep`, every case's scene (`<family>_<index>.json`) and meshes are written into
/// that directory, with `truth.json` (each case's description and truth), to be run again
/// with `spots-cli verify`; otherwise they live in a temporary directory.
///
/// # Errors
/// A generator bug, a file that cannot be written, or a pipeline failure on a case.
pub fn run(
    families: &[Family],
    cases: usize,
    seed: u64,
    backends: &[&dyn PhysicsBackend],
    keep: Option<&Path>,
) -> Result<TruthReport, BenchError> {
    let t0 = std::time::Instant::now();
    let tmp;
    let dir = match keep {
        Some(d) => d,
        None => {
            tmp = crate::tempfile_dir()?;
            tmp.path()
        }
    };
    let mut all = Vec::new();
    for &f in families {
        for i in 0..cases {
            let c = generate(f, i, seed, dir)?;
            if keep.is_some() {
                let path = dir.join(format!("{}_{i}.json", f.name()));
                let text = serde_json::to_string_pretty(&c.source.scene).map_err(|e| {
                    BenchError::Generator {
                        what: format!("truth case {}_{i}", f.name()),
                        message: format!("cannot be written as JSON: {e}"),
                    }
                })?;
                std::fs::write(&path, text).map_err(|source| BenchError::Io { path, source })?;
            }
            all.push(c);
        }
    }
    if let Some(dir) = keep {
        let index: Vec<Value> = all
            .iter()
            .map(|c| {
                json!({"scene": format!("{}_{}.json", c.family.name(), c.index),
                       "family": c.family, "index": c.index,
                       "description": c.description, "stays": c.stays})
            })
            .collect();
        let path = dir.join("truth.json");
        let text = serde_json::to_string_pretty(&index).map_err(|e| BenchError::Generator {
            what: "truth.json".into(),
            message: format!("cannot be written as JSON: {e}"),
        })?;
        std::fs::write(&path, text).map_err(|source| BenchError::Io { path, source })?;
    }
    let records: Vec<CaseRecord> = all
        .par_iter()
        .map(|c| run_case(c, backends))
        .collect::<Result<_, _>>()?;
    let mut families_out = Vec::new();
    for &f in families {
        let recs: Vec<&CaseRecord> = records.iter().filter(|r| r.family == f).collect();
        let engines = backends
            .iter()
            .enumerate()
            .map(|(k, b)| {
                let mut s = EngineScore {
                    backend: b.name().to_owned(),
                    cases: recs.len(),
                    ..Default::default()
                };
                for r in &recs {
                    let v = r.verdicts[k].stable;
                    if v == r.stays {
                        s.correct += 1;
                    } else if v {
                        s.false_accepts += 1;
                    } else {
                        s.false_rejects += 1;
                    }
                }
                s.accuracy = s.correct as f64 / s.cases.max(1) as f64;
                s
            })
            .collect();
        let agree = recs
            .iter()
            .filter(|r| r.verdicts.windows(2).all(|w| w[0].stable == w[1].stable))
            .count();
        families_out.push(FamilyReport {
            family: f,
            cases: recs.len(),
            stays: recs.iter().filter(|r| r.stays).count(),
            engines,
            agreement: agree as f64 / recs.len().max(1) as f64,
        });
    }
    Ok(TruthReport {
        spots_version: env!("CARGO_PKG_VERSION").to_owned(),
        seed,
        cases_per_family: cases,
        backends: backends.iter().map(|b| b.name().to_owned()).collect(),
        wall_seconds: t0.elapsed().as_secs_f64(),
        families: families_out,
        wrong: records
            .into_iter()
            .filter(|r| r.verdicts.iter().any(|v| v.stable != r.stays))
            .collect(),
    })
}

/// Runs one case on every backend.
///
/// # Errors
/// A pipeline failure.
pub fn run_case(c: &Case, backends: &[&dyn PhysicsBackend]) -> Result<CaseRecord, BenchError> {
    let mut verdicts = Vec::new();
    for b in backends {
        let opts = spots_core::pipeline::VerifyOptions {
            exhaustive: Some(true),
            ..Default::default()
        };
        let run = spots_core::verify(&c.source, *b, &opts, &|_| {})?;
        let t = run
            .result
            .tested
            .first()
            .ok_or_else(|| BenchError::Generator {
                what: format!("truth case {}_{}", c.family.name(), c.index),
                message: "no candidate was tested".into(),
            })?;
        verdicts.push(CaseVerdict {
            backend: b.name().to_owned(),
            stable: t.stable,
            end: t.end,
            max_tilt_deg: t.max_tilt_deg,
            max_drift: t.max_drift,
            end_speed: t.end_speed,
        });
    }
    Ok(CaseRecord {
        family: c.family,
        index: c.index,
        description: c.description.clone(),
        stays: c.stays,
        verdicts,
    })
}

/// The report as markdown: one row per family and engine, then the wrong cases.
pub fn markdown(r: &TruthReport) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "Physics truth: {} cases per family, seed {}, engines {} ({:.1} s)\n",
        r.cases_per_family,
        r.seed,
        r.backends.join(", "),
        r.wall_seconds
    );
    o.push_str(
        "| family | cases (stay) | engine | accuracy | false accepts | false rejects | agreement |\n",
    );
    o.push_str("|---|---|---|---|---|---|---|\n");
    for f in &r.families {
        for (k, e) in f.engines.iter().enumerate() {
            let _ = writeln!(
                o,
                "| {} | {} | {} | {:.3} | {} | {} | {} |",
                if k == 0 { f.family.name() } else { "" },
                if k == 0 {
                    format!("{} ({})", f.cases, f.stays)
                } else {
                    String::new()
                },
                e.backend,
                e.accuracy,
                e.false_accepts,
                e.false_rejects,
                if k == 0 {
                    format!("{:.3}", f.agreement)
                } else {
                    String::new()
                },
            );
        }
    }
    if !r.wrong.is_empty() {
        let _ = writeln!(o, "\nWrong verdicts ({}):\n", r.wrong.len());
        for c in &r.wrong {
            let v: Vec<String> = c
                .verdicts
                .iter()
                .map(|v| {
                    format!(
                        "{} {:?} (tilt {:.1} deg, drift {:.3} m, end {:.3} m/s {:.2} rad/s)",
                        v.backend,
                        v.end,
                        v.max_tilt_deg,
                        v.max_drift,
                        v.end_speed[0],
                        v.end_speed[1]
                    )
                })
                .collect();
            let _ = writeln!(
                o,
                "- {} #{}: {} (truth: {}): {}",
                c.family.name(),
                c.index,
                c.description,
                if c.stays { "stays" } else { "falls" },
                v.join("; ")
            );
        }
    }
    o
}
