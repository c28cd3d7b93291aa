//! The six scenarios of the paper's Table I as seeded, randomized scene generators.
//!
//! They are the Rust counterparts of `scripts/make_assets.py` (same parts, same plate, same
//! shelf construction), with the quantities the paper varied drawn per trial: the rack's
//! type, size, gap, pose and yaw; the shelf's size, position and yaw; which genres sit on
//! which tier; which objects, colours and shapes sit on which tier and which criterion the
//! instruction names. Every trial's ground-truth receptacle comes from the generator (the
//! rule that built the scene), never from a reasoner, as a box in the world against which a
//! returned pose is checked geometrically.
//!
//! Scenes are written as JSON values (as the Python generator does) and go through the
//! ordinary parser and validation, so a generated scene is exactly a scene a user could
//! write. Fixed items stand exactly on their boards; nothing starts interpenetrating.

use std::fmt;
use std::path::Path;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use serde_json::{Value, json};
use spots_core::load::SceneSource;

use crate::BenchError;
use spots_core::math::{DQuat, DVec3, Pose};

/// One of the paper's six scenarios.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Scenario {
    /// Dish rack whose slots are barely wider than the plate.
    DishRackSmall,
    /// Dish rack with medium slots.
    DishRackMedium,
    /// Dish rack with wide slots (the plate leans far).
    DishRackLarge,
    /// Two-tier bookshelf: one tier of books, one of glasses.
    BookshelfTwoTier,
    /// Three-tier bookshelf, one genre per tier, "sort the books by genre".
    BookshelfThreeTier,
    /// Three-tier shelf of snacks, drinks and glassware; the instruction names colour,
    /// object property or shape (drawn per trial).
    CategoryShelf,
}

impl Scenario {
    /// All six, in the paper's order.
    pub const ALL: [Scenario; 6] = [
        Scenario::DishRackSmall,
        Scenario::DishRackMedium,
        Scenario::DishRackLarge,
        Scenario::BookshelfTwoTier,
        Scenario::BookshelfThreeTier,
        Scenario::CategoryShelf,
    ];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Scenario::DishRackSmall => "dish_rack_small",
            Scenario::DishRackMedium => "dish_rack_medium",
            Scenario::DishRackLarge => "dish_rack_large",
            Scenario::BookshelfTwoTier => "bookshelf_two_tier",
            Scenario::BookshelfThreeTier => "bookshelf_three_tier",
            Scenario::CategoryShelf => "category_shelf",
        }
    }

    /// Parses a command-line name.
    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == s)
    }

    /// The scenario's column heading in the tables.
    pub fn heading(self) -> &'static str {
        match self {
            Scenario::DishRackSmall => "Dish rack, small gap",
            Scenario::DishRackMedium => "Dish rack, medium gap",
            Scenario::DishRackLarge => "Dish rack, large gap",
            Scenario::BookshelfTwoTier => "Bookshelf, two tiers",
            Scenario::BookshelfThreeTier => "Bookshelf, three tiers",
            Scenario::CategoryShelf => "Category shelf",
        }
    }

    fn id(self) -> u64 {
        Self::ALL.iter().position(|s| *s == self).unwrap_or(0) as u64
    }
}

impl fmt::Display for Scenario {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The ground-truth reasonable receptacle of a trial: its name and a box in the world.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GroundTruth {
    /// The receptacle's name in the scene (an object or a region).
    pub receptacle: String,
    /// Why it is the right one (the generator's rule).
    pub rule: String,
    /// World position of the box centre, metres.
    pub center: [f64; 3],
    /// World orientation of the box `[w, x, y, z]`.
    pub quaternion: [f64; 4],
    /// Half extents of the box, metres.
    pub half_extents: [f64; 3],
}

impl GroundTruth {
    fn new(receptacle: &str, rule: String, pose: Pose, half_extents: [f64; 3]) -> Self {
        let q = pose.rotation;
        Self {
            receptacle: receptacle.to_owned(),
            rule,
            center: pose.position.to_array(),
            quaternion: [q.w, q.x, q.y, q.z],
            half_extents,
        }
    }

    /// Whether a point (a returned pose's position: the target's frame origin) lies inside
    /// the box. Judged from the generator's geometry alone, never from `r_r`.
    pub fn contains(&self, p: [f64; 3]) -> bool {
        let q = self.quaternion;
        let rot = DQuat::from_xyzw(q[1], q[2], q[3], q[0]);
        let local = rot.inverse() * (DVec3::from_array(p) - DVec3::from_array(self.center));
        local
            .abs()
            .cmple(DVec3::from_array(self.half_extents))
            .all()
    }
}

/// One generated trial.
#[derive(Clone, Debug)]
pub struct Trial {
    /// Trial number within the scenario, from 0.
    pub index: usize,
    /// The trial's seed (scene generation, the verifier's perturbations and sampling).
    pub seed: u64,
    /// The variant drawn (category shelf: `colour`, `property` or `shape`).
    pub variant: Option<String>,
    /// What was drawn, in words.
    pub description: String,
    /// The scene, validated.
    pub source: SceneSource,
    /// The ground truth.
    pub truth: GroundTruth,
}

/// SplitMix64: a well-mixed 64-bit hash of a seed, for deriving independent seeds.
pub fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of trial `index` of `scenario` under the run's seed.
pub fn trial_seed(seed: u64, scenario: Scenario, index: usize) -> u64 {
    mix(mix(seed ^ (scenario.id() << 48)) ^ index as u64)
}

/// Generates trial `index` of `scenario`. `base_dir` holds the generated plate mesh
/// (see [`write_meshes`]).
///
/// # Errors
/// A generated scene that fails validation (a bug in the generator, reported as such).
pub fn generate(
    scenario: Scenario,
    index: usize,
    seed: u64,
    base_dir: &Path,
) -> Result<Trial, BenchError> {
    let tseed = trial_seed(seed, scenario, index);
    let mut d = Draw(ChaCha8Rng::seed_from_u64(tseed));
    let g = match scenario {
        Scenario::DishRackSmall => dish_rack(&mut d, RackSize::Small),
        Scenario::DishRackMedium => dish_rack(&mut d, RackSize::Medium),
        Scenario::DishRackLarge => dish_rack(&mut d, RackSize::Large),
        Scenario::BookshelfTwoTier => bookshelf_two_tier(&mut d),
        Scenario::BookshelfThreeTier => bookshelf_three_tier(&mut d),
        Scenario::CategoryShelf => category_shelf(&mut d),
    };
    let mut scene = g.scene;
    scene["version"] = json!(1);
    scene["params"] = json!({ "seed": tseed });
    let text = scene.to_string();
    let what = format!("generated scene of {scenario} trial {index}");
    let invalid = |e: &dyn std::fmt::Display| BenchError::Generator {
        what: what.clone(),
        message: format!("invalid (generator bug): {e}"),
    };
    let parsed = spots_core::load::parse_scene(&text).map_err(|e| invalid(&e))?;
    let mut source = spots_core::load::from_scene(parsed, base_dir).map_err(|e| invalid(&e))?;
    if !g.extra_points.is_empty() {
        // A candidate set is points, a grid or surfaces, one of them: turn the surfaces
        // into their points (the same ray casts `verify` would do) and add the extra ones.
        let prepared = spots_core::prepare::PreparedScene::new(&source).map_err(|e| invalid(&e))?;
        let spec = &source.scene.candidates;
        let mut points = Vec::new();
        for name in spec.on.iter().flatten() {
            if let Some(bi) = prepared.fixed.iter().position(|b| &b.name == name) {
                let spacing = spec
                    .spacing
                    .unwrap_or(spots_core::candidates::DEFAULT_ON_SPACING);
                points.extend(
                    spots_core::candidates::support_points(&prepared, bi, spacing)
                        .map_err(|e| invalid(&e))?
                        .into_iter()
                        .map(|p| p.to_array()),
                );
            }
        }
        points.extend(g.extra_points.iter().copied());
        let mut scene = source.scene.clone();
        scene.candidates.on = None;
        scene.candidates.spacing = None;
        scene.candidates.points = Some(points);
        source = spots_core::load::from_scene(scene, base_dir).map_err(|e| invalid(&e))?;
    }
    Ok(Trial {
        index,
        seed: tseed,
        variant: g.variant,
        description: g.description,
        source,
        truth: g.truth,
    })
}

/// Writes the meshes the generated scenes refer to (the dinner plate) into `dir`.
///
/// # Errors
/// I/O errors, naming the file.
pub fn write_meshes(dir: &Path) -> Result<(), BenchError> {
    let path = dir.join(PLATE_FILE);
    std::fs::write(&path, plate_obj()).map_err(|source| BenchError::Io { path, source })
}

struct Generated {
    scene: Value,
    /// Candidate points added to those of `candidates.on`.
    extra_points: Vec<[f64; 3]>,
    truth: GroundTruth,
    variant: Option<String>,
    description: String,
}

/// A seeded source of the generator's draws.
struct Draw(ChaCha8Rng);

impl Draw {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.0.random::<f64>()
    }

    fn int(&mut self, lo: usize, hi_inclusive: usize) -> usize {
        self.0.random_range(lo..=hi_inclusive)
    }

    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.0.random_range(0..items.len())]
    }

    fn shuffle<T>(&mut self, items: &mut [T]) {
        for i in (1..items.len()).rev() {
            let j = self.0.random_range(0..=i);
            items.swap(i, j);
        }
    }
}

fn r6(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

fn pos(p: DVec3) -> Value {
    json!([r6(p.x), r6(p.y), r6(p.z)])
}

fn yawed(yaw_deg: f64) -> DQuat {
    DQuat::from_rotation_z(yaw_deg.to_radians())
}

// ---------------------------------------------------------------- dish racks

const PLATE_FILE: &str = "plate.obj";
const PLATE_SIDES: usize = 32;
const PLATE_RADIUS: f64 = 0.12;
const TABLE_TOP_Z: f64 = 0.75;
const TABLE: [f64; 2] = [1.2, 0.8];
const RIDGE: f64 = 0.004;
const RACK_BASE_H: f64 = 0.01;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum RackSize {
    Small,
    Medium,
    Large,
}

/// The dinner plate of `scripts/make_assets.py`, vertex for vertex: 0.24 m across, 12 mm
/// thick at the centre (r < 0.085 m), tapering to a 3 mm rim. Convex, 32-sided, axis z.
pub fn plate_obj() -> String {
    use std::fmt::Write;
    let n = PLATE_SIDES;
    let rings = [
        (0.085, 0.006),
        (PLATE_RADIUS, 0.0015),
        (PLATE_RADIUS, -0.0015),
        (0.085, -0.006),
    ];
    let mut o =
        String::from("# dinner plate: radius 0.12 m, 12 mm thick centre, 3 mm rim, axis z\n");
    for (rad, z) in rings {
        for k in 0..n {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            let _ = writeln!(o, "v {:.6} {:.6} {:.6}", rad * a.cos(), rad * a.sin(), z);
        }
    }
    o.push_str("v 0 0 0.006\nv 0 0 -0.006\n");
    let (top, bottom) = (4 * n + 1, 4 * n + 2);
    for i in 0..3 {
        for k in 0..n {
            let k2 = (k + 1) % n;
            let (a, b) = (i * n + k + 1, i * n + k2 + 1);
            let (c, dd) = ((i + 1) * n + k2 + 1, (i + 1) * n + k + 1);
            let _ = writeln!(o, "f {a} {dd} {c}");
            let _ = writeln!(o, "f {a} {c} {b}");
        }
    }
    for k in 0..n {
        let k2 = (k + 1) % n;
        let _ = writeln!(o, "f {top} {} {}", k + 1, k2 + 1);
        let _ = writeln!(o, "f {bottom} {} {}", 3 * n + k2 + 1, 3 * n + k + 1);
    }
    o
}

fn table() -> Value {
    let top = 0.04;
    let mut parts = vec![json!({
        "pose": {"position": [0.0, 0.0, TABLE_TOP_Z - top / 2.0]},
        "geometry": {"type": "box", "size": [TABLE[0], TABLE[1], top]},
    })];
    for sx in [-1.0, 1.0] {
        for sy in [-1.0, 1.0] {
            parts.push(json!({
                "pose": {"position": [sx * 0.55, sy * 0.35, (TABLE_TOP_Z - top) / 2.0]},
                "geometry": {"type": "box", "size": [0.05, 0.05, TABLE_TOP_Z - top]},
            }));
        }
    }
    json!({
        "name": "table", "label": "table", "attributes": {"material": "wood"},
        "fixed": true, "receptacle": true,
        "geometry": {"type": "compound", "parts": parts}, "friction": 0.6,
    })
}

/// Draws a rack and builds the dish-rack scene: the rack on a table (both receptacles), the
/// plate upright leaning 3 degrees, candidates on the rack and a few on the bare table.
fn dish_rack(d: &mut Draw, size: RackSize) -> Generated {
    // Clear gap between tine rows: the shipped racks have 0.022, 0.032 and 0.042 m.
    let gap = match size {
        RackSize::Small => d.uniform(0.020, 0.024),
        RackSize::Medium => d.uniform(0.030, 0.034),
        RackSize::Large => d.uniform(0.040, 0.044),
    };
    let round = d.0.random_bool(0.5);
    let tine = d.uniform(0.005, 0.007);
    let tine_h = d.uniform(0.10, 0.12);
    let col_pitch = d.uniform(0.026, 0.034);
    let base = [d.uniform(0.26, 0.34), d.uniform(0.20, 0.28)];
    let yaw = d.uniform(-180.0, 180.0);
    let rot = yawed(yaw);
    // Keep the whole rack on the table whatever the yaw.
    let reach = 0.5 * (base[0].hypot(base[1]));
    let cx = d.uniform(
        -(TABLE[0] / 2.0 - reach - 0.02),
        TABLE[0] / 2.0 - reach - 0.02,
    );
    let cy = d.uniform(
        -(TABLE[1] / 2.0 - reach - 0.02),
        TABLE[1] / 2.0 - reach - 0.02,
    );
    let rack_pos = DVec3::new(cx, cy, TABLE_TOP_Z);

    let mut parts = vec![json!({
        "pose": {"position": [0.0, 0.0, RACK_BASE_H / 2.0]},
        "geometry": {"type": "box", "size": [r6(base[0]), r6(base[1]), RACK_BASE_H]},
    })];
    let pitch = gap + tine;
    let n_rows = ((base[1] - tine) / pitch).floor() as usize + 1;
    let y0 = -((n_rows - 1) as f64) * pitch / 2.0;
    let n_cols = ((base[0] - tine) / col_pitch).floor() as usize + 1;
    let x0 = -((n_cols - 1) as f64) * col_pitch / 2.0;
    // Cross ridges between tine columns: the plate's rim rests on two of them.
    for j in 0..n_cols - 1 {
        parts.push(json!({
            "pose": {"position": [r6(x0 + (j as f64 + 0.5) * col_pitch), 0.0, r6(RACK_BASE_H + RIDGE / 2.0)]},
            "geometry": {"type": "box", "size": [RIDGE, r6(base[1]), RIDGE]},
        }));
    }
    let tine_geom = if round {
        json!({"type": "cylinder", "radius": r6(tine / 2.0), "length": r6(tine_h)})
    } else {
        json!({"type": "box", "size": [r6(tine), r6(tine), r6(tine_h)]})
    };
    for i in 0..n_rows {
        for j in 0..n_cols {
            parts.push(json!({
                "pose": {"position": [r6(x0 + j as f64 * col_pitch), r6(y0 + i as f64 * pitch), r6(RACK_BASE_H + tine_h / 2.0)]},
                "geometry": tine_geom,
            }));
        }
    }
    let size_name = match size {
        RackSize::Small => "small",
        RackSize::Medium => "medium",
        RackSize::Large => "large",
    };
    let rack = json!({
        "name": "rack", "label": "dish rack",
        "attributes": {"gap": size_name, "material": "plastic"},
        "pose": {"position": pos(rack_pos), "rpy_deg": [0.0, 0.0, r6(yaw)]},
        "fixed": true, "receptacle": true,
        "geometry": {"type": "compound", "parts": parts}, "friction": 0.6,
    });

    // A few candidate points on the bare table, clear of the rack: the reasonable receptacle
    // is a choice, and an upright plate on a flat table is a real (unstable) option.
    let mut table_points: Vec<[f64; 3]> = Vec::new();
    let mut tries = 0;
    while table_points.len() < 12 && tries < 1000 {
        tries += 1;
        let p = DVec3::new(
            d.uniform(-TABLE[0] / 2.0 + 0.15, TABLE[0] / 2.0 - 0.15),
            d.uniform(-TABLE[1] / 2.0 + 0.15, TABLE[1] / 2.0 - 0.15),
            TABLE_TOP_Z,
        );
        if (p - rack_pos).truncate().length() > reach + PLATE_RADIUS + 0.03 {
            table_points.push([r6(p.x), r6(p.y), r6(p.z)]);
        }
    }

    let plate = json!({
        "name": "plate", "label": "dinner plate",
        "attributes": {"colour": "white", "material": "ceramic", "shape": "round"},
        "geometry": {"type": "mesh", "file": PLATE_FILE},
        "mass": 0.5, "friction": 0.6,
        "orientations": [{"name": "upright", "rpy_deg": [87.0, 0.0, 0.0]}],
    });
    let scene = json!({
        "objects": [table(), rack],
        "target": plate,
        "candidates": {"on": ["rack"], "spacing": 0.012, "yaw_deg": [r6(yaw)]},
    });
    // The rack's footprint, from the base up to well above the tines (an upright plate's
    // centre sits about a radius above the base).
    let height = RACK_BASE_H + tine_h + 0.15;
    let truth = GroundTruth::new(
        "rack",
        "a plate belongs in the dish rack".into(),
        Pose::new(rack_pos + rot * DVec3::new(0.0, 0.0, height / 2.0), rot),
        [base[0] / 2.0, base[1] / 2.0, height / 2.0],
    );
    Generated {
        scene,
        extra_points: table_points,
        truth,
        variant: None,
        description: format!(
            "{} tines {:.1} mm, gap {:.1} mm, {} x {} rows, base {:.0} x {:.0} mm, yaw {:.0} deg, at ({:.2}, {:.2})",
            if round { "round" } else { "square" },
            tine * 1e3,
            gap * 1e3,
            n_rows,
            n_cols,
            base[0] * 1e3,
            base[1] * 1e3,
            yaw,
            cx,
            cy
        ),
    }
}

// ---------------------------------------------------------------- shelves

const BOARD: f64 = 0.02;
const BOOK: [f64; 3] = [0.03, 0.16, 0.23];

/// A shelf drawn per trial: size, position on the floor and yaw.
struct Shelf {
    width: f64,
    depth: f64,
    tier_h: f64,
    tiers: usize,
    pose: Pose,
    yaw: f64,
}

impl Shelf {
    fn draw(d: &mut Draw, tiers: usize) -> Self {
        let width = d.uniform(0.70, 0.90);
        let depth = d.uniform(0.26, 0.34);
        let tier_h = d.uniform(0.32, 0.38);
        let yaw = d.uniform(-180.0, 180.0);
        let p = DVec3::new(d.uniform(-0.5, 0.5), d.uniform(-0.5, 0.5), 0.0);
        Self {
            width,
            depth,
            tier_h,
            tiers,
            pose: Pose::new(p, yawed(yaw)),
            yaw,
        }
    }

    fn floor_z(&self, tier: usize) -> f64 {
        tier as f64 * self.tier_h + BOARD
    }

    /// World position of a point given in the shelf frame.
    fn world(&self, local: DVec3) -> DVec3 {
        self.pose.transform_point(local)
    }

    /// The shelf object with one region per tier (`tiers`: name and label, bottom first).
    fn object(&self, name: &str, label: &str, tiers: &[(&str, &str)]) -> Value {
        let (w, dp, h) = (self.width, self.depth, self.tier_h);
        let height = self.tiers as f64 * h + BOARD;
        let mut parts = Vec::new();
        for k in 0..=self.tiers {
            parts.push(json!({
                "pose": {"position": [0.0, 0.0, r6(k as f64 * h + BOARD / 2.0)]},
                "geometry": {"type": "box", "size": [r6(w), r6(dp), BOARD]},
            }));
        }
        for sx in [-1.0, 1.0] {
            parts.push(json!({
                "pose": {"position": [r6(sx * (w / 2.0 + BOARD / 2.0)), 0.0, r6(height / 2.0)]},
                "geometry": {"type": "box", "size": [BOARD, r6(dp), r6(height)]},
            }));
        }
        parts.push(json!({
            "pose": {"position": [0.0, r6(dp / 2.0 + BOARD / 2.0), r6(height / 2.0)]},
            "geometry": {"type": "box", "size": [r6(w + 2.0 * BOARD), BOARD, r6(height)]},
        }));
        let regions: Vec<Value> = tiers
            .iter()
            .enumerate()
            .map(|(k, (rname, rlabel))| {
                json!({
                    "name": rname, "label": rlabel,
                    "pose": {"position": [0.0, 0.0, r6(self.floor_z(k) + (h - BOARD) / 2.0)]},
                    "size": [r6(w), r6(dp), r6(h - BOARD)],
                })
            })
            .collect();
        json!({
            "name": name, "label": label, "fixed": true,
            "pose": {"position": pos(self.pose.position), "rpy_deg": [0.0, 0.0, r6(self.yaw)]},
            "geometry": {"type": "compound", "parts": parts},
            "regions": regions, "friction": 0.6,
        })
    }

    /// The ground truth for tier `k`: the region's box, exactly.
    fn truth(&self, name: &str, k: usize, rule: String) -> GroundTruth {
        let c = self.world(DVec3::new(
            0.0,
            0.0,
            self.floor_z(k) + (self.tier_h - BOARD) / 2.0,
        ));
        GroundTruth::new(
            name,
            rule,
            Pose::new(c, self.pose.rotation),
            [
                self.width / 2.0,
                self.depth / 2.0,
                (self.tier_h - BOARD) / 2.0,
            ],
        )
    }

    /// A fixed item standing on tier `k` at `x` along the shelf (shelf frame); `shape` is
    /// its geometry and half height.
    fn item(
        &self,
        name: &str,
        label: &str,
        attrs: Value,
        shape: (Value, f64),
        k: usize,
        x: f64,
    ) -> Value {
        let (geometry, half_h) = shape;
        let p = self.world(DVec3::new(x, 0.0, self.floor_z(k) + half_h));
        json!({
            "name": name, "label": label, "attributes": attrs, "fixed": true,
            "pose": {"position": pos(p), "rpy_deg": [0.0, 0.0, r6(self.yaw)]},
            "geometry": geometry,
        })
    }

    /// `n` slots of width `w` for items on one tier: a run from the left or right end (or
    /// split over both), leaving the middle free for the target.
    fn slots(&self, d: &mut Draw, n: usize, w: f64, gap: f64) -> Vec<f64> {
        let half = self.width / 2.0 - 0.01;
        let pitch = w + gap;
        let left = match d.int(0, 2) {
            0 => n,
            1 => 0,
            _ => n / 2,
        };
        let start = d.uniform(0.0, 0.04);
        let mut xs: Vec<f64> = (0..left)
            .map(|i| -half + start + w / 2.0 + i as f64 * pitch)
            .collect();
        xs.extend((0..n - left).map(|i| half - start - w / 2.0 - i as f64 * pitch));
        xs
    }
}

fn floor() -> Value {
    json!({
        "name": "floor", "label": "floor", "fixed": true,
        "pose": {"position": [0.0, 0.0, -0.05]},
        "geometry": {"type": "box", "size": [4.0, 4.0, 0.1]},
    })
}

fn shelf_candidates(shelf: &Shelf) -> Value {
    json!({"on": ["shelf"], "spacing": 0.03, "yaw_deg": [r6(shelf.yaw)]})
}

fn book_target(genre: &str, colour: &str) -> Value {
    json!({
        "name": "book", "label": "book",
        "attributes": {"genre": genre, "colour": colour},
        "geometry": {"type": "box", "size": BOOK},
        "mass": 0.4, "friction": 0.6,
        "orientations": [{"name": "standing"}],
    })
}

const COLOURS: [&str; 6] = ["red", "blue", "green", "black", "white", "yellow"];

fn books_on_tier(
    d: &mut Draw,
    shelf: &Shelf,
    out: &mut Vec<Value>,
    tier: usize,
    prefix: &str,
    genres: &[&str],
) {
    let n = d.int(3, 6);
    for (i, x) in shelf.slots(d, n, BOOK[0], 0.01).into_iter().enumerate() {
        let genre = *d.pick(genres);
        let colour = *d.pick(&COLOURS);
        out.push(shelf.item(
            &format!("{prefix}_{i}"),
            "book",
            json!({"genre": genre, "colour": colour}),
            (json!({"type": "box", "size": BOOK}), BOOK[2] / 2.0),
            tier,
            x,
        ));
    }
}

/// Two tiers: books (of mixed genres) on one, wine glasses on the other; a book to put
/// away, no instruction. Truth: the tier with the books.
fn bookshelf_two_tier(d: &mut Draw) -> Generated {
    let shelf = Shelf::draw(d, 2);
    let tiers = [
        ("lower_tier", "lower tier of the bookshelf"),
        ("upper_tier", "upper tier of the bookshelf"),
    ];
    let books_tier = d.int(0, 1);
    let mut objs = vec![floor(), shelf.object("shelf", "bookshelf", &tiers)];
    let genres = ["novel", "textbook", "poetry", "history", "biography"];
    books_on_tier(d, &shelf, &mut objs, books_tier, "book", &genres);
    let n_glass = d.int(2, 4);
    for (i, x) in shelf.slots(d, n_glass, 0.07, 0.06).into_iter().enumerate() {
        objs.push(shelf.item(
            &format!("wine_glass_{i}"),
            "wine glass",
            json!({"material": "glass", "property": "fragile"}),
            (
                json!({"type": "cylinder", "radius": 0.035, "length": 0.16}),
                0.08,
            ),
            1 - books_tier,
            x,
        ));
    }
    let genre = *d.pick(&genres);
    let colour = *d.pick(&COLOURS);
    let (name, _) = tiers[books_tier];
    Generated {
        scene: json!({
            "objects": objs,
            "target": book_target(genre, colour),
            "candidates": shelf_candidates(&shelf),
            "instruction": "",
        }),
        extra_points: Vec::new(),
        truth: shelf.truth(
            name,
            books_tier,
            "books go with the books, not with the glasses".into(),
        ),
        variant: None,
        description: format!(
            "shelf {:.0} x {:.0} mm, tiers {:.0} mm, yaw {:.0} deg; books on the {name}; target a {colour} {genre}",
            shelf.width * 1e3,
            shelf.depth * 1e3,
            shelf.tier_h * 1e3,
            shelf.yaw
        ),
    }
}

/// Three tiers, one genre each; "sort the books by genre". Truth: the target's genre's tier.
fn bookshelf_three_tier(d: &mut Draw) -> Generated {
    let shelf = Shelf::draw(d, 3);
    let tiers = [
        ("bottom_tier", "bottom tier of the bookshelf"),
        ("middle_tier", "middle tier of the bookshelf"),
        ("top_tier", "top tier of the bookshelf"),
    ];
    let mut pool = vec![
        "textbook",
        "novel",
        "fairy tale",
        "poetry",
        "history",
        "cookbook",
        "comic book",
    ];
    d.shuffle(&mut pool);
    let genres = &pool[..3];
    let mut objs = vec![floor(), shelf.object("shelf", "bookshelf", &tiers)];
    for (t, g) in genres.iter().enumerate() {
        books_on_tier(d, &shelf, &mut objs, t, &g.replace(' ', "_"), &[*g]);
    }
    let k = d.int(0, 2);
    let colour = *d.pick(&COLOURS);
    let (name, _) = tiers[k];
    Generated {
        scene: json!({
            "objects": objs,
            "target": book_target(genres[k], colour),
            "candidates": shelf_candidates(&shelf),
            "instruction": "sort the books by genre",
        }),
        extra_points: Vec::new(),
        truth: shelf.truth(
            name,
            k,
            format!("the {} books are on the {name}", genres[k]),
        ),
        variant: None,
        description: format!(
            "shelf {:.0} x {:.0} mm, tiers {:.0} mm, yaw {:.0} deg; genres bottom to top: {}; target a {colour} {}",
            shelf.width * 1e3,
            shelf.depth * 1e3,
            shelf.tier_h * 1e3,
            shelf.yaw,
            genres.join(", "),
            genres[k]
        ),
    }
}

/// One kind of item of the category shelf.
struct ItemKind {
    name: &'static str,
    label: &'static str,
    category: &'static str,
    colour: &'static str,
    shape: &'static str,
    property: &'static str,
    /// `(geometry, half height, footprint width along the shelf)`.
    geometry: fn() -> (Value, f64, f64),
}

impl ItemKind {
    fn attrs(&self) -> Value {
        let mut a = json!({"category": self.category, "colour": self.colour, "shape": self.shape, "property": self.property});
        if self.category == "glassware" {
            a["material"] = json!("glass");
        }
        a
    }

    fn attr(&self, key: &str) -> &'static str {
        match key {
            "colour" => self.colour,
            "shape" => self.shape,
            _ => self.property,
        }
    }
}

fn snack_box() -> (Value, f64, f64) {
    (json!({"type": "box", "size": [0.06, 0.15, 0.2]}), 0.1, 0.06)
}
fn banana_geom() -> (Value, f64, f64) {
    (
        json!({"type": "capsule", "radius": 0.02, "length": 0.12}),
        0.08,
        0.04,
    )
}
fn bottle_geom() -> (Value, f64, f64) {
    (
        json!({"type": "cylinder", "radius": 0.035, "length": 0.25}),
        0.125,
        0.07,
    )
}
fn cup_geom() -> (Value, f64, f64) {
    (
        json!({"type": "cylinder", "radius": 0.035, "length": 0.16}),
        0.08,
        0.07,
    )
}

/// The three groups of the shipped category shelf; the drinks' colour is drawn per trial.
fn groups(drink_colour: &'static str) -> [Vec<ItemKind>; 3] {
    [
        vec![
            ItemKind {
                name: "cookies",
                label: "box of cookies",
                category: "snack",
                colour: "yellow",
                shape: "box",
                property: "dry",
                geometry: snack_box,
            },
            ItemKind {
                name: "crackers",
                label: "box of crackers",
                category: "snack",
                colour: "yellow",
                shape: "box",
                property: "dry",
                geometry: snack_box,
            },
            ItemKind {
                name: "banana",
                label: "banana",
                category: "fruit",
                colour: "yellow",
                shape: "curved",
                property: "perishable",
                geometry: banana_geom,
            },
        ],
        vec![
            ItemKind {
                name: "soda",
                label: "bottle of soda",
                category: "beverage",
                colour: drink_colour,
                shape: "bottle",
                property: "liquid",
                geometry: bottle_geom,
            },
            ItemKind {
                name: "juice",
                label: "bottle of juice",
                category: "beverage",
                colour: drink_colour,
                shape: "bottle",
                property: "liquid",
                geometry: bottle_geom,
            },
        ],
        vec![
            ItemKind {
                name: "glass_cup_0",
                label: "glass cup",
                category: "glassware",
                colour: "clear",
                shape: "cylinder",
                property: "fragile",
                geometry: cup_geom,
            },
            ItemKind {
                name: "glass_cup_1",
                label: "glass cup",
                category: "glassware",
                colour: "clear",
                shape: "cylinder",
                property: "fragile",
                geometry: cup_geom,
            },
        ],
    ]
}

/// A target of the category shelf: name, label, attributes, geometry and mass.
struct TargetKind {
    name: &'static str,
    label: &'static str,
    category: &'static str,
    colour: &'static str,
    shape: &'static str,
    property: &'static str,
    geometry: Value,
    mass: f64,
}

impl TargetKind {
    fn attr(&self, key: &str) -> &'static str {
        match key {
            "colour" => self.colour,
            "shape" => self.shape,
            _ => self.property,
        }
    }

    fn json(&self) -> Value {
        json!({
            "name": self.name, "label": self.label,
            "attributes": {"category": self.category, "colour": self.colour, "shape": self.shape, "property": self.property},
            "geometry": self.geometry, "mass": self.mass,
            "orientations": [{"name": "upright"}],
        })
    }
}

fn cylinder(radius: f64, length: f64) -> Value {
    json!({"type": "cylinder", "radius": radius, "length": length})
}

/// Three tiers of snacks, drinks and glassware in a drawn order; the variant (colour,
/// property or shape) picks the instruction and a target whose category points elsewhere.
/// Truth: the one tier whose items share the named attribute with the target.
fn category_shelf(d: &mut Draw) -> Generated {
    let shelf = Shelf::draw(d, 3);
    let tiers = [
        ("bottom_tier", "bottom tier of the shelf"),
        ("middle_tier", "middle tier of the shelf"),
        ("top_tier", "top tier of the shelf"),
    ];
    let variant = *d.pick(&["colour", "property", "shape"]);
    let drink_colour = *d.pick(&["red", "green", "orange"]);
    let (target, instruction) = match variant {
        "colour" => (
            match drink_colour {
                // A fruit the colour of the drinks: colour, not category, decides.
                "red" => TargetKind {
                    name: "strawberry",
                    label: "strawberry",
                    category: "fruit",
                    colour: "red",
                    shape: "round",
                    property: "perishable",
                    geometry: cylinder(0.02, 0.04),
                    mass: 0.02,
                },
                "green" => TargetKind {
                    name: "lime",
                    label: "lime",
                    category: "fruit",
                    colour: "green",
                    shape: "round",
                    property: "perishable",
                    geometry: cylinder(0.025, 0.05),
                    mass: 0.07,
                },
                _ => TargetKind {
                    name: "orange",
                    label: "orange",
                    category: "fruit",
                    colour: "orange",
                    shape: "round",
                    property: "perishable",
                    geometry: cylinder(0.035, 0.07),
                    mass: 0.15,
                },
            },
            "sort by colour",
        ),
        "property" => (
            if d.0.random_bool(0.5) {
                TargetKind {
                    name: "wine_glass",
                    label: "wine glass",
                    category: "glassware",
                    colour: drink_colour,
                    shape: "stemmed",
                    property: "fragile",
                    geometry: cylinder(0.035, 0.18),
                    mass: 0.2,
                }
            } else {
                TargetKind {
                    name: "teacup",
                    label: "porcelain teacup",
                    category: "tableware",
                    colour: "white",
                    shape: "cup",
                    property: "fragile",
                    geometry: cylinder(0.04, 0.07),
                    mass: 0.15,
                }
            },
            "group the objects by object property",
        ),
        _ => (
            if d.0.random_bool(0.5) {
                // A clear bottle: shape says drinks, colour says glassware.
                TargetKind {
                    name: "water_bottle",
                    label: "bottle of water",
                    category: "beverage",
                    colour: "clear",
                    shape: "bottle",
                    property: "liquid",
                    geometry: cylinder(0.035, 0.22),
                    mass: 0.5,
                }
            } else {
                // A box of tea: shape says snacks, category says drinks.
                TargetKind {
                    name: "tea_box",
                    label: "box of tea",
                    category: "beverage",
                    colour: "green",
                    shape: "box",
                    property: "dry",
                    geometry: json!({"type": "box", "size": [0.07, 0.12, 0.06]}),
                    mass: 0.1,
                }
            },
            "sort by shape",
        ),
    };
    let mut order = [0usize, 1, 2];
    d.shuffle(&mut order);
    let groups = groups(drink_colour);
    let mut objs = vec![floor(), shelf.object("shelf", "shelf", &tiers)];
    let mut truth_tier = None;
    for (tier, &g) in order.iter().enumerate() {
        let kinds = &groups[g];
        if kinds
            .iter()
            .any(|k| k.attr(variant) == target.attr(variant))
        {
            truth_tier = Some(tier);
        }
        let widths: Vec<f64> = kinds.iter().map(|k| (k.geometry)().2).collect();
        let wmax = widths.iter().copied().fold(0.0, f64::max);
        let mut xs = shelf.slots(d, kinds.len(), wmax, 0.04);
        d.shuffle(&mut xs);
        for (k, x) in kinds.iter().zip(xs) {
            let (geom, half_h, _) = (k.geometry)();
            objs.push(shelf.item(k.name, k.label, k.attrs(), (geom, half_h), tier, x));
        }
    }
    // Exactly one group shares the named attribute with the target (by construction).
    let tier = truth_tier.unwrap_or(0);
    let (name, _) = tiers[tier];
    let group_names = ["snacks", "drinks", "glassware"];
    Generated {
        scene: json!({
            "objects": objs,
            "target": target.json(),
            "candidates": shelf_candidates(&shelf),
            "instruction": instruction,
        }),
        extra_points: Vec::new(),
        truth: shelf.truth(
            name,
            tier,
            format!(
                "{variant} {:?}: the {} on the {name} share it",
                target.attr(variant),
                group_names[order[tier]]
            ),
        ),
        variant: Some(variant.to_owned()),
        description: format!(
            "{variant}: {} ({}), drinks {drink_colour}; bottom to top: {}; shelf {:.0} x {:.0} mm, tiers {:.0} mm, yaw {:.0} deg",
            target.label,
            instruction,
            order
                .iter()
                .map(|&g| group_names[g])
                .collect::<Vec<_>>()
                .join(", "),
            shelf.width * 1e3,
            shelf.depth * 1e3,
            shelf.tier_h * 1e3,
            shelf.yaw
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plate_matches_the_shipped_mesh() {
        let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/meshes/plate.obj");
        let text = std::fs::read_to_string(shipped).expect("assets/meshes/plate.obj");
        assert_eq!(plate_obj(), text);
    }

    #[test]
    fn every_scenario_generates_valid_scenes_with_truth_among_receptacles() {
        let dir = tempfile::tempdir().expect("tempdir");
        write_meshes(dir.path()).expect("mesh");
        for s in Scenario::ALL {
            for i in 0..4 {
                let t = generate(s, i, 7, dir.path()).expect("valid scene");
                let sc = &t.source.scene;
                let names: Vec<&str> = sc
                    .objects
                    .iter()
                    .flat_map(|o| {
                        o.regions
                            .iter()
                            .map(|r| r.name.as_str())
                            .chain(o.receptacle.then_some(o.name.as_str()))
                    })
                    .collect();
                assert!(
                    names.contains(&t.truth.receptacle.as_str()),
                    "{s} {i}: {names:?}"
                );
                // The truth box's centre is inside itself, and the scene is prepared cleanly.
                assert!(t.truth.contains(t.truth.center));
                spots_core::prepare::PreparedScene::new(&t.source).expect("prepares");
            }
        }
    }

    #[test]
    fn trials_are_seeded() {
        let dir = tempfile::tempdir().expect("tempdir");
        let a = generate(Scenario::CategoryShelf, 3, 1, dir.path()).expect("a");
        let b = generate(Scenario::CategoryShelf, 3, 1, dir.path()).expect("b");
        let c = generate(Scenario::CategoryShelf, 4, 1, dir.path()).expect("c");
        assert_eq!(a.source.scene, b.source.scene);
        assert_ne!(a.source.scene, c.source.scene);
    }

    #[test]
    fn category_variants_are_all_drawn() {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut seen = std::collections::BTreeSet::new();
        for i in 0..20 {
            let t = generate(Scenario::CategoryShelf, i, 0, dir.path()).expect("trial");
            seen.insert(t.variant.expect("variant"));
        }
        assert_eq!(seen.len(), 3, "{seen:?}");
    }
}
