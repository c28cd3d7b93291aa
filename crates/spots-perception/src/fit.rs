//! Pose of a known object from observed surface points: ICP against the object's exact
//! collision geometry (closest points by parry's point projection, not a sampled copy).
//!
//! The object is taken to rest upright (world z up), so the fit has four degrees of
//! freedom: a yaw about world z and a translation. That is how objects stand on tables
//! and shelves; tagged objects get all six from their tag instead.

use std::path::Path;

use glam::{DMat4, DQuat, DVec3};
use parry3d::shape::SharedShape;
use rayon::prelude::*;
use spots_core::geometry::{ConvexPart, MeshCache, convex_parts, parry_compound, to_pvec};
use spots_core::scene::Geometry;

use crate::error::PerceptionError;

/// A fitted pose with its quality.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseFit {
    /// Position of the object's frame in the world, metres.
    pub position: [f64; 3],
    /// Orientation `[w, x, y, z]` (a yaw about world z).
    pub quaternion: [f64; 4],
    /// The yaw about world z, degrees.
    pub yaw_deg: f64,
    /// Root mean square distance of the inliers (within 5 mm) to the fitted surface, metres.
    pub rms: f64,
    /// Fraction of the points used within 5 mm of the fitted surface.
    pub inlier_fraction: f64,
    /// How many points were used (after subsampling).
    pub points_used: usize,
    /// ICP iterations of the winning start.
    pub iterations: usize,
}

impl PoseFit {
    /// The pose as a homogeneous matrix `T_world_object`.
    pub fn matrix(&self) -> DMat4 {
        let q = DQuat::from_xyzw(
            self.quaternion[1],
            self.quaternion[2],
            self.quaternion[3],
            self.quaternion[0],
        );
        DMat4::from_rotation_translation(q, DVec3::from_array(self.position))
    }
}

struct Model {
    shape: SharedShape,
    /// Vertices of the parts, body frame (for the initial guess).
    vertices: Vec<DVec3>,
}

impl Model {
    fn new(parts: &[ConvexPart]) -> Self {
        Self {
            shape: parry_compound(parts),
            vertices: parts.iter().flat_map(ConvexPart::sample_points).collect(),
        }
    }

    /// Closest point of the model surface to `p` (body frame).
    fn closest(&self, p: DVec3) -> DVec3 {
        let pr = self.shape.project_local_point(to_pvec(p), false);
        DVec3::new(
            f64::from(pr.point.x),
            f64::from(pr.point.y),
            f64::from(pr.point.z),
        )
    }
}

#[derive(Clone, Copy, Debug)]
struct State {
    yaw: f64,
    t: DVec3,
}

impl State {
    fn rot(&self) -> DQuat {
        DQuat::from_rotation_z(self.yaw)
    }
}

struct Outcome {
    state: State,
    rms: f64,
    inliers: f64,
    iterations: usize,
}

/// The diagonal of the model's bounding box, metres.
fn model_size(model: &Model) -> f64 {
    let (lo, hi) = model.vertices.iter().fold(
        (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    (hi - lo).length()
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i]
}

/// Robust box of points: 0.5th to 99.5th percentile in x and y, 99th percentile in z.
fn robust_box(pts: &[DVec3]) -> (DVec3, DVec3) {
    let axis = |f: fn(&DVec3) -> f64| {
        let mut v: Vec<f64> = pts.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v
    };
    let (x, y, z) = (axis(|p| p.x), axis(|p| p.y), axis(|p| p.z));
    (
        DVec3::new(quantile(&x, 0.005), quantile(&y, 0.005), quantile(&z, 0.01)),
        DVec3::new(quantile(&x, 0.995), quantile(&y, 0.995), quantile(&z, 0.99)),
    )
}

/// The starting translation for a yaw: the model's box centred on the observed points' in
/// x and y, and its top level with theirs (the camera sees objects from above).
fn initial_translation(model: &Model, obs: &[DVec3], yaw: f64) -> DVec3 {
    let r = DQuat::from_rotation_z(yaw);
    let mv: Vec<DVec3> = model.vertices.iter().map(|v| r * *v).collect();
    let (mlo, mhi) = mv.iter().fold(
        (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let (olo, ohi) = robust_box(obs);
    let c = |lo: DVec3, hi: DVec3| (lo + hi) * 0.5;
    let (mc, oc) = (c(mlo, mhi), c(olo, ohi));
    DVec3::new(oc.x - mc.x, oc.y - mc.y, ohi.z - mhi.z)
}

/// Robust ICP: each observed point is paired with the closest model point, weighted by a
/// Cauchy kernel of scale `c` (annealed from `c0` down to `floor`), and the best
/// yaw-and-translation step is applied, until it vanishes.
///
/// With a `viewpoint` (the camera position, world frame) the step is point-to-plane: a
/// visible point sees the camera, so nudging it towards the camera leaves the object and
/// the closest model point of the nudged point gives the surface normal there. Planes then
/// slide freely along themselves and converge in a few iterations. Without one the step is
/// point-to-point (closed form).
fn icp(
    model: &Model,
    obs: &[DVec3],
    mut s: State,
    it_max: usize,
    c0: f64,
    floor: f64,
    viewpoint: Option<DVec3>,
) -> Outcome {
    let mut it = 0;
    let mut c = c0.max(floor);
    while it < it_max {
        it += 1;
        let r = s.rot();
        let rinv = r.inverse();
        let view_m = viewpoint.map(|v| rinv * (v - s.t));
        // Correspondences in the world: observed point, closest model point, model normal.
        let pairs: Vec<(DVec3, DVec3, DVec3, f64)> = obs
            .par_iter()
            .map(|p| {
                let pm = rinv * (*p - s.t);
                let q = model.closest(pm);
                let n = view_m.map_or(DVec3::ZERO, |v| {
                    let out = pm + (v - pm).normalize_or_zero() * NORMAL_PROBE;
                    (out - model.closest(out)).normalize_or_zero()
                });
                (*p, r * q + s.t, r * n, (pm - q).length())
            })
            .collect();
        let w: Vec<f64> = pairs
            .iter()
            .map(|x| 1.0 / (1.0 + (x.3 / c).powi(2)))
            .collect();
        let sw: f64 = w.iter().sum();
        if sw <= 1e-12 {
            break;
        }
        let cq = pairs.iter().zip(&w).map(|(x, w)| x.1 * *w).sum::<DVec3>() / sw;
        let (dyaw, dt) = if viewpoint.is_some() {
            plane_step(&pairs, &w, cq, sw)
        } else {
            point_step(&pairs, &w, cq, sw)
        };
        // Rotate about z through cq, then translate.
        let dr = DQuat::from_rotation_z(dyaw);
        s = State {
            yaw: s.yaw + dyaw,
            t: dr * (s.t - cq) + cq + dt,
        };
        let settled = dyaw.abs() < 1e-7 && dt.length() < 1e-7;
        if settled && c <= floor {
            break;
        }
        c = (c * 0.8).max(floor);
    }
    let (rms, inliers) = residuals(model, obs, s, INLIER_DISTANCE);
    Outcome {
        state: s,
        rms,
        inliers,
        iterations: it,
    }
}

/// How far (m) a visible point is nudged towards the camera to find the surface normal.
const NORMAL_PROBE: f64 = 0.003;

type Pair = (DVec3, DVec3, DVec3, f64);

/// Closed-form weighted yaw and translation (about `cq`) moving model points onto points.
fn point_step(pairs: &[Pair], w: &[f64], cq: DVec3, sw: f64) -> (f64, DVec3) {
    let cp = pairs.iter().zip(w).map(|(x, w)| x.0 * *w).sum::<DVec3>() / sw;
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for ((p, q, _, _), w) in pairs.iter().zip(w) {
        let (a, b) = (*q - cq, *p - cp);
        sxx += w * (a.x * b.x + a.y * b.y);
        sxy += w * (a.x * b.y - a.y * b.x);
    }
    (sxy.atan2(sxx), cp - cq)
}

/// Linearised weighted point-to-plane step: yaw about z through `cq` and a translation,
/// damped slightly so that directions no surface constrains stay put.
fn plane_step(pairs: &[Pair], w: &[f64], cq: DVec3, sw: f64) -> (f64, DVec3) {
    let mut a = [[0.0f64; 4]; 4];
    let mut b = [0.0f64; 4];
    for ((p, q, n, _), w) in pairs.iter().zip(w) {
        if *n == DVec3::ZERO {
            continue;
        }
        let j = [n.dot(DVec3::Z.cross(*q - cq)), n.x, n.y, n.z];
        let e = n.dot(*p - *q);
        for r in 0..4 {
            b[r] += w * j[r] * e;
            for c in 0..4 {
                a[r][c] += w * j[r] * j[c];
            }
        }
    }
    for (k, row) in a.iter_mut().enumerate() {
        row[k] += 1e-9 * sw;
    }
    let m = glam::DMat4::from_cols_array_2d(&a); // symmetric: rows and columns agree
    let x = m.inverse() * glam::DVec4::from_array(b);
    if !x.is_finite() {
        return (0.0, DVec3::ZERO);
    }
    (x.x, DVec3::new(x.y, x.z, x.w))
}

/// Points farther than this (m) from the fitted surface are outliers in the reported RMS.
const INLIER_DISTANCE: f64 = 0.005;

/// RMS distance of the inliers (within `thr`) and the inlier fraction at state `s`.
fn residuals(model: &Model, obs: &[DVec3], s: State, thr: f64) -> (f64, f64) {
    let rinv = s.rot().inverse();
    let d: Vec<f64> = obs
        .par_iter()
        .map(|p| {
            let pm = rinv * (*p - s.t);
            (pm - model.closest(pm)).length()
        })
        .collect();
    let inl: Vec<f64> = d.iter().copied().filter(|x| *x <= thr).collect();
    if inl.is_empty() {
        return (f64::INFINITY, 0.0);
    }
    let rms = (inl.iter().map(|x| x * x).sum::<f64>() / inl.len() as f64).sqrt();
    (rms, inl.len() as f64 / d.len() as f64)
}

/// Truncated quadratic loss: how well a state explains the points (lower is better).
fn score(model: &Model, obs: &[DVec3], s: State, tau: f64) -> f64 {
    let rinv = s.rot().inverse();
    obs.par_iter()
        .map(|p| {
            let pm = rinv * (*p - s.t);
            (pm - model.closest(pm)).length().min(tau).powi(2)
        })
        .sum::<f64>()
        / obs.len().max(1) as f64
}

/// Options of [`fit_points`] and [`fit_geometry`].
#[derive(Clone, Debug)]
pub struct FitOptions {
    /// Start from this yaw (radians) only, instead of 24 starts 15 degrees apart.
    pub yaw: Option<f64>,
    /// Use at most this many points (evenly subsampled), 1 to 1,000,000.
    pub max_points: usize,
    /// Iterations of the final refinement, 1 to 100,000.
    pub iterations: usize,
    /// The smallest scale (m) of the robust kernel: about the depth noise, in (0, 1].
    pub inlier_floor: f64,
    /// The camera position (world frame) the points were seen from: enables point-to-plane.
    pub viewpoint: Option<DVec3>,
}

impl Default for FitOptions {
    /// 24 yaw starts, 3,000 points, 300 iterations, a 2 mm kernel floor, no viewpoint.
    fn default() -> Self {
        Self {
            yaw: None,
            max_points: 3000,
            iterations: 300,
            inlier_floor: 0.002,
            viewpoint: None,
        }
    }
}

impl FitOptions {
    /// Checks every option is in range, naming the bad one.
    ///
    /// # Errors
    /// An option out of its range.
    pub fn check(&self) -> Result<(), PerceptionError> {
        let bad = |field: &str, m: String| Err(PerceptionError::input(field, m));
        if self.yaw.is_some_and(|y| !y.is_finite()) {
            return bad("yaw_deg", format!("must be finite, got {:?}", self.yaw));
        }
        if !(self.inlier_floor.is_finite() && self.inlier_floor > 0.0 && self.inlier_floor <= 1.0) {
            return bad(
                "inlier_floor",
                format!("must be in (0, 1] metres, got {}", self.inlier_floor),
            );
        }
        if !(1..=1_000_000).contains(&self.max_points) {
            return bad(
                "max_points",
                format!("must be from 1 to 1000000, got {}", self.max_points),
            );
        }
        if !(1..=100_000).contains(&self.iterations) {
            return bad(
                "iterations",
                format!("must be from 1 to 100000, got {}", self.iterations),
            );
        }
        if let Some(v) = self.viewpoint
            && !(v.is_finite() && v.abs().max_element() <= spots_core::limits::MAX_COORDINATE)
        {
            return bad(
                "viewpoint",
                format!("must be finite and within the coordinate limit, got {v}"),
            );
        }
        Ok(())
    }
}

/// Fits the pose of `parts` (body frame) to observed world points.
///
/// # Errors
/// Too few points, or a geometry with no parts.
pub fn fit_points(
    parts: &[ConvexPart],
    obs: &[DVec3],
    o: &FitOptions,
) -> Result<PoseFit, PerceptionError> {
    if parts.is_empty() {
        return Err(PerceptionError::input("geometry", "has no collision parts"));
    }
    if obs.len() < 10 {
        return Err(PerceptionError::input(
            "points",
            format!("need at least 10 points to fit a pose, got {}", obs.len()),
        ));
    }
    let model = Model::new(parts);
    let step = obs.len().div_ceil(o.max_points.max(10));
    let pts: Vec<DVec3> = obs.iter().step_by(step).copied().collect();
    let yaws: Vec<f64> = match o.yaw {
        Some(y) => vec![y],
        // Every 15 degrees: the principal axis of a partial view is not to be trusted.
        None => (0..24).map(|k| f64::from(k) * 15f64.to_radians()).collect(),
    };
    // A short run from every start on a subsample, then the best few refined on all points.
    let coarse_step = pts.len().div_ceil(800);
    let few: Vec<DVec3> = pts.iter().step_by(coarse_step).copied().collect();
    let size = model_size(&model);
    let c0 = (0.05 * size).max(o.inlier_floor);
    let mut coarse: Vec<(f64, State)> = yaws
        .iter()
        .map(|&yaw| {
            let s = State {
                yaw,
                t: initial_translation(&model, &few, yaw),
            };
            let out = icp(&model, &few, s, 25, c0, o.inlier_floor, o.viewpoint);
            (
                score(&model, &few, out.state, 2.0 * INLIER_DISTANCE),
                out.state,
            )
        })
        .collect();
    coarse.sort_by(|a, b| a.0.total_cmp(&b.0));
    let fine = coarse
        .iter()
        .take(3)
        .map(|(_, s)| {
            icp(
                &model,
                &pts,
                *s,
                o.iterations,
                4.0 * o.inlier_floor,
                o.inlier_floor,
                o.viewpoint,
            )
        })
        .min_by(|a, b| {
            score(&model, &pts, a.state, 2.0 * INLIER_DISTANCE).total_cmp(&score(
                &model,
                &pts,
                b.state,
                2.0 * INLIER_DISTANCE,
            ))
        })
        .ok_or_else(|| PerceptionError::Runtime("no fit start".to_owned()))?;
    let yaw = fine.state.yaw.rem_euclid(std::f64::consts::TAU);
    let q = DQuat::from_rotation_z(yaw);
    Ok(PoseFit {
        position: fine.state.t.to_array(),
        quaternion: [q.w, q.x, q.y, q.z],
        yaw_deg: yaw.to_degrees(),
        rms: fine.rms,
        inlier_fraction: fine.inliers,
        points_used: pts.len(),
        iterations: fine.iterations,
    })
}

/// Fits the upright pose of an object with geometry `geometry` (its mesh and URDF paths
/// relative to `base_dir`) to observed world-frame points. Non-finite points are dropped
/// first.
///
/// # Errors
/// Bad options, too few points, a point past [`spots_core::limits::MAX_COORDINATE`], a
/// geometry the core refuses or with a part of no volume, or a fit that diverged.
pub fn fit_geometry(
    geometry: &Geometry,
    base_dir: &Path,
    points: &[DVec3],
    o: &FitOptions,
) -> Result<PoseFit, PerceptionError> {
    o.check()?;
    let obs: Vec<DVec3> = points.iter().copied().filter(|p| p.is_finite()).collect();
    let far = spots_core::limits::MAX_COORDINATE;
    if let Some(p) = obs.iter().find(|p| p.abs().max_element() > far) {
        return Err(PerceptionError::input(
            "points",
            format!("a point lies at {p}, past {far} m from the origin (units must be metres)"),
        ));
    }
    let parts = convex_parts(geometry, "geometry", base_dir, &mut MeshCache::default())?;
    if parts
        .iter()
        .any(|p| p.shape.volume().is_nan() || p.shape.volume() <= 0.0)
    {
        return Err(PerceptionError::input(
            "geometry",
            "has a part with no volume (sizes and radii must be positive)",
        ));
    }
    let fit = fit_points(&parts, &obs, o)?;
    if !(fit
        .position
        .iter()
        .chain(&fit.quaternion)
        .all(|x| x.is_finite()))
    {
        return Err(PerceptionError::Runtime(
            "the pose fit diverged (a non-finite pose); check the points".to_owned(),
        ));
    }
    Ok(fit)
}
