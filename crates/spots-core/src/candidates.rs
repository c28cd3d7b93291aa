//! Candidate generation and placement: scene -> candidate poses.
//!
//! A candidate is a support point × an allowed orientation × a yaw. [`place`] turns it
//! into a start pose by lifting the target above the point and lowering it with a shape
//! cast until it touches, leaving a small gap: never a fixed z offset, never interpenetrating.

use parry3d::math::{Pose as PPose, Vec3 as PVec3};
use parry3d::query::{Ray, ShapeCastOptions};
use serde::Serialize;

use crate::cancel::Cancel;
use crate::error::{SceneError, SpotsError};
use crate::geometry::{to_ppose, to_pvec};
use crate::math::{DQuat, DVec3, Pose};
use crate::prepare::PreparedScene;
use crate::scene::CandidateSpec;

/// Surfaces whose normal is within this angle of world +z count as upward-facing supports.
pub const MAX_SUPPORT_SLOPE_DEG: f64 = 30.0;
/// Default spacing (m) of the ray-cast grid for `candidates.on`.
pub const DEFAULT_ON_SPACING: f64 = 0.02;

/// One candidate: a point, an orientation and a yaw.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Candidate {
    /// Index in the candidate list (also seeds this candidate's perturbations).
    pub index: usize,
    /// The support point in metres.
    pub point: [f64; 3],
    /// Index into the target's allowed orientations.
    pub orientation: usize,
    /// Extra yaw about world z, in degrees.
    pub yaw_deg: f64,
    /// The object whose surface the point lies on, for `on` candidates.
    pub support: Option<String>,
    #[serde(skip)]
    /// World rotation: `Rz(yaw) * orientation`.
    pub rotation: DQuat,
}

/// The outcome of placing a candidate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Placement {
    /// The start pose of the target, `gap` above its support.
    Placed(Pose),
    /// The lifted start pose overlaps the environment.
    Blocked,
    /// Nothing below the point within `max_drop`.
    NoSupport,
}

/// Generates the candidate set of a scene.
///
/// # Errors
/// An empty candidate set (e.g. `on` objects with no upward-facing surface), naming the field.
pub fn generate(scene: &PreparedScene, spec: &CandidateSpec) -> Result<Vec<Candidate>, SceneError> {
    generate_cancellable(scene, spec, Cancel::NONE).map_err(crate::cancel::scene_only)
}

/// [`generate`], asking `cancel` between rows of grid points and of ray casts.
///
/// # Errors
/// As [`generate`] (as [`SpotsError::Scene`]), and [`SpotsError::Cancelled`] once `cancel`
/// is set.
pub fn generate_cancellable(
    scene: &PreparedScene,
    spec: &CandidateSpec,
    cancel: Cancel<'_>,
) -> Result<Vec<Candidate>, SpotsError> {
    let mut points: Vec<([f64; 3], Option<String>)> = Vec::new();
    if let Some(p) = &spec.points {
        points.extend(p.iter().map(|p| (*p, None)));
    }
    if let Some(g) = &spec.grid {
        // Validation bounded the count (`limits::MAX_CANDIDATES`), so these fit a usize.
        let n = |k: usize| g.points_per_axis()[k] as usize;
        for i in 0..n(0) {
            cancel.check()?;
            for j in 0..n(1) {
                for k in 0..n(2) {
                    points.push((
                        [
                            g.min[0] + i as f64 * g.spacing,
                            g.min[1] + j as f64 * g.spacing,
                            g.min[2] + k as f64 * g.spacing,
                        ],
                        None,
                    ));
                }
            }
        }
    }
    if let Some(on) = &spec.on {
        let spacing = spec.spacing.unwrap_or(DEFAULT_ON_SPACING);
        for (i, name) in on.iter().enumerate() {
            let Some(bi) = scene.fixed.iter().position(|b| &b.name == name) else {
                return Err(SceneError::new(
                    format!("candidates.on[{i}]"),
                    format!("{name:?} is not a fixed object; supports must be fixed"),
                )
                .into());
            };
            let found = support_points_cancellable(scene, bi, spacing, cancel)?
                .map_err(|m| SceneError::new("candidates.spacing", format!("on {name:?}: {m}")))?;
            if found.is_empty() {
                return Err(SceneError::new(
                    format!("candidates.on[{i}]"),
                    format!("{name:?} has no upward-facing surface at spacing {spacing} m"),
                )
                .into());
            }
            points.extend(
                found
                    .into_iter()
                    .map(|p| (p.to_array(), Some(name.clone()))),
            );
        }
    }
    let yaws = spec.yaw_deg.clone().unwrap_or_else(|| vec![0.0]);
    let (np, no, ny) = (points.len(), scene.orientations.len(), yaws.len());
    crate::limits::count(
        np as f64 * no as f64 * ny as f64,
        crate::limits::MAX_CANDIDATES,
        "candidates",
        &format!("{np} points × {no} orientations × {ny} yaws"),
    )?;
    let mut out = Vec::with_capacity(points.len() * yaws.len() * scene.orientations.len());
    for (n, (point, support)) in points.iter().enumerate() {
        if n % 4096 == 0 {
            cancel.check()?;
        }
        for (oi, (_, q)) in scene.orientations.iter().enumerate() {
            for &yaw in &yaws {
                out.push(Candidate {
                    index: out.len(),
                    point: *point,
                    orientation: oi,
                    yaw_deg: yaw,
                    support: support.clone(),
                    rotation: (DQuat::from_rotation_z(yaw.to_radians()) * *q).normalize(),
                });
            }
        }
    }
    if out.is_empty() {
        return Err(SceneError::new("candidates", "empty candidate set").into());
    }
    Ok(out)
}

/// Upward-facing surface points of fixed body `bi`, sampled by vertical rays on a grid.
///
/// Every surface along each ray counts (so all tiers of a shelf are found), as long as it
/// faces up and the space just above it is free.
///
/// # Errors
/// More than [`crate::limits::MAX_SURFACE_SAMPLES`] rays (the footprint over `spacing`
/// squared), checked before any is cast.
pub fn support_points(
    scene: &PreparedScene,
    bi: usize,
    spacing: f64,
) -> Result<Vec<DVec3>, String> {
    support_points_cancellable(scene, bi, spacing, Cancel::NONE)
        .unwrap_or_else(|_| Err("cancelled".to_owned()))
}

/// [`support_points`], asking `cancel` before each row of rays: `Err` once it is set, else
/// what [`support_points`] returns.
///
/// # Errors
/// [`SpotsError::Cancelled`] once `cancel` is set.
pub fn support_points_cancellable(
    scene: &PreparedScene,
    bi: usize,
    spacing: f64,
    cancel: Cancel<'_>,
) -> Result<Result<Vec<DVec3>, String>, SpotsError> {
    let compound = scene
        .static_shape
        .as_compound()
        .expect("static_shape is built as a compound");
    let parts = compound.shapes();
    let aabbs = compound.aabbs();
    let mut lo = PVec3::splat(f32::MAX);
    let mut hi = PVec3::splat(f32::MIN);
    for (k, a) in aabbs.iter().enumerate() {
        if scene.static_owner[k] == bi {
            lo = lo.min(a.mins);
            hi = hi.max(a.maxs);
        }
    }
    if lo.x > hi.x {
        return Ok(Ok(Vec::new()));
    }
    let top = compound.local_aabb().maxs.z + 0.05;
    let min_nz = MAX_SUPPORT_SLOPE_DEG.to_radians().cos() as f32;
    // One ray at the centre of each `spacing`-sized cell of the footprint, the cell count
    // rounded: no ray runs along the body's outer edge, and a footprint that is a whole
    // number of spacings (the usual case for designed assets) is far from the rounding
    // boundary, so a micrometre of pose noise does not add or drop a row.
    let cells = |extent: f32| (f64::from(extent) / spacing).round().max(1.0);
    let rays = cells(hi.x - lo.x) * cells(hi.y - lo.y);
    // Also catches the infinity of a subnormal spacing.
    if !rays.is_finite() || rays > crate::limits::MAX_SURFACE_SAMPLES as f64 {
        return Ok(Err(format!(
            "a {:.3} m × {:.3} m footprint at spacing {spacing} m needs {rays:.3e} ray casts; \
             the limit is {:e}: use a coarser spacing",
            hi.x - lo.x,
            hi.y - lo.y,
            crate::limits::MAX_SURFACE_SAMPLES
        )));
    }
    let (nx, ny) = (cells(hi.x - lo.x) as usize, cells(hi.y - lo.y) as usize);
    let ox = f64::from(lo.x) + (f64::from(hi.x - lo.x) - (nx - 1) as f64 * spacing) / 2.0;
    let oy = f64::from(lo.y) + (f64::from(hi.y - lo.y) - (ny - 1) as f64 * spacing) / 2.0;
    let mut out = Vec::new();
    for i in 0..nx {
        cancel.check()?;
        for j in 0..ny {
            let x = (ox + i as f64 * spacing) as f32;
            let y = (oy + j as f64 * spacing) as f32;
            let ray = Ray::new(PVec3::new(x, y, top), PVec3::new(0.0, 0.0, -1.0));
            let mut hits: Vec<(f32, usize)> = Vec::new();
            for (k, (pose, shape)) in parts.iter().enumerate() {
                let a = &aabbs[k];
                if x < a.mins.x || x > a.maxs.x || y < a.mins.y || y > a.maxs.y {
                    continue;
                }
                if let Some(h) = shape.cast_ray_and_get_normal(pose, &ray, f32::MAX, true)
                    && h.normal.z >= min_nz
                {
                    hits.push((h.time_of_impact, k));
                }
            }
            hits.sort_by(|a, b| a.0.total_cmp(&b.0));
            for (toi, k) in hits {
                if scene.static_owner[k] != bi {
                    continue;
                }
                let p = ray.point_at(toi);
                let above = p + PVec3::new(0.0, 0.0, 0.005);
                let free = !parts.iter().any(|(pose, s)| s.contains_point(pose, above));
                if free {
                    out.push(DVec3::new(f64::from(p.x), f64::from(p.y), f64::from(p.z)));
                }
            }
        }
    }
    out.dedup_by(|a, b| (*a - *b).length() < 1e-6);
    Ok(Ok(out))
}

/// Places a candidate: lift above the point (as far as fits, up to `placement.lift`), check
/// clearance, shape-cast down, leave `gap`.
///
/// The lift is found by a cast *up* from the target resting `gap` above the point: the
/// target rises at most `lift`, and stops `gap` below the first obstacle above it, so a book
/// fits under the next shelf board. When that resting pose itself overlaps something (the
/// point is not on a surface, say), the full `lift` is tried instead. Either way the start
/// pose never overlaps anything; if it would, the candidate is `Blocked`.
pub fn place(scene: &PreparedScene, c: &Candidate) -> Placement {
    let pp = &scene.params.placement;
    let rot = c.rotation;
    let prot = to_ppose(&Pose::new(DVec3::ZERO, rot));
    let aabb = scene.target_shape.compute_aabb(&prot);
    let lowest = f64::from(aabb.mins.z);
    let at = |lift: f64| {
        Pose::new(
            DVec3::new(c.point[0], c.point[1], c.point[2] + lift - lowest),
            rot,
        )
    };
    let tshape = scene.target_shape.as_ref();
    let obstacles = || {
        std::iter::once((PPose::IDENTITY, &scene.static_shape))
            .chain(scene.loose_shapes.iter().map(|(p, s)| (*p, s)))
    };
    let overlaps = |pose: &Pose| {
        let pp = to_ppose(pose);
        obstacles().any(|(opose, oshape)| {
            crate::prepare::penetrates(&pp, &scene.target_shape, &opose, oshape)
        })
    };
    // The first hit of a cast from `from` along `dir` within `max` (m), over every obstacle.
    let cast = |from: &Pose, dir: DVec3, max: f64| -> Option<f32> {
        let pfrom = to_ppose(from);
        obstacles()
            .filter_map(|(opose, oshape)| {
                parry3d::query::cast_shapes(
                    &pfrom,
                    to_pvec(dir),
                    tshape,
                    &opose,
                    PVec3::ZERO,
                    oshape.as_ref(),
                    ShapeCastOptions::with_max_time_of_impact(max as f32),
                )
                .ok()
                .flatten()
                .map(|h| h.time_of_impact)
            })
            .reduce(f32::min)
    };
    let rest = at(pp.gap);
    let lift = if pp.lift <= pp.gap || overlaps(&rest) {
        pp.lift
    } else {
        let up = pp.lift - pp.gap;
        match cast(&rest, DVec3::Z, up) {
            Some(toi) => pp.gap + (f64::from(toi) - pp.gap).max(0.0),
            None => pp.lift,
        }
    };
    let start = at(lift);
    if overlaps(&start) {
        return Placement::Blocked;
    }
    match cast(&start, -DVec3::Z, lift + pp.max_drop) {
        None => Placement::NoSupport,
        Some(toi) => {
            let drop = (f64::from(toi) - pp.gap).max(0.0);
            Placement::Placed(Pose::new(start.position - DVec3::Z * drop, rot))
        }
    }
}
