//! Loading and validating scenes: every error names the file, the field and what is wrong.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use crate::error::SceneError;
use crate::scene::{
    CandidateSpec, Criterion, FORMAT_VERSION, Geometry, MeshCollision, Object, OrientationSpec,
    Params, PoseSpec, Scene, Target,
};

/// A scene with the directory its relative paths resolve against.
#[derive(Clone, Debug)]
pub struct SceneSource {
    /// The parsed, validated scene.
    pub scene: Scene,
    /// Where relative mesh and URDF paths resolve (the scene file's directory).
    pub base_dir: PathBuf,
    /// The file it came from, if any.
    pub file: Option<PathBuf>,
}

/// Parses and validates a scene file.
///
/// # Errors
/// A [`SceneError`] naming the file and field for unreadable files, malformed JSON,
/// unknown fields, and every validation failure (see [`validate`]).
pub fn load_scene(path: &Path) -> Result<SceneSource, SceneError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| SceneError::new("(file)", format!("cannot read: {e}")).in_file(path))?;
    let base_dir = path
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."));
    let scene = parse_scene(&text).map_err(|e| e.in_file(path))?;
    validate(&scene, &base_dir).map_err(|e| e.in_file(path))?;
    Ok(SceneSource {
        scene,
        base_dir,
        file: Some(path.to_path_buf()),
    })
}

/// Parses scene JSON without validating it. Errors name the JSON path of the bad field.
///
/// # Errors
/// Malformed JSON, wrong types and unknown fields.
pub fn parse_scene(text: &str) -> Result<Scene, SceneError> {
    parse_json(text)
}

/// Parses any serde type from JSON, naming the JSON path on error.
///
/// # Errors
/// Malformed JSON, wrong types and unknown fields.
pub fn parse_json<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, SceneError> {
    let de = &mut serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let field = if path == "." {
            "(root)".to_owned()
        } else {
            path
        };
        let inner = e.into_inner();
        let message = if inner.is_syntax() || inner.is_eof() {
            format!("malformed JSON: {inner}")
        } else {
            inner.to_string()
        };
        SceneError::new(field, message)
    })
}

/// A scene built in code, validated; relative paths resolve against `base_dir`.
///
/// # Errors
/// See [`validate`].
pub fn from_scene(scene: Scene, base_dir: impl Into<PathBuf>) -> Result<SceneSource, SceneError> {
    let base_dir = base_dir.into();
    validate(&scene, &base_dir)?;
    Ok(SceneSource {
        scene,
        base_dir,
        file: None,
    })
}

/// Checks everything serde cannot: finite numbers, positive sizes and masses, unique names,
/// existing files, a non-empty candidate set and known objects in `candidates.on`.
///
/// # Errors
/// The first problem found, with its field path.
pub fn validate(scene: &Scene, base_dir: &Path) -> Result<(), SceneError> {
    if scene.version != FORMAT_VERSION {
        return Err(SceneError::new(
            "version",
            format!(
                "unsupported version {}, expected {FORMAT_VERSION}",
                scene.version
            ),
        ));
    }
    let mut names = BTreeSet::new();
    for (i, obj) in scene.objects.iter().enumerate() {
        let f = format!("objects[{i}]");
        validate_object(obj, &f, base_dir)?;
        if !names.insert(obj.name.as_str()) {
            return Err(SceneError::new(
                format!("{f}.name"),
                format!("duplicate object name {:?}", obj.name),
            ));
        }
    }
    for (i, obj) in scene.objects.iter().enumerate() {
        for (k, r) in obj.regions.iter().enumerate() {
            let f = format!("objects[{i}].regions[{k}]");
            if r.name.trim().is_empty() {
                return Err(SceneError::new(format!("{f}.name"), "must not be empty"));
            }
            if !names.insert(r.name.as_str()) {
                return Err(SceneError::new(
                    format!("{f}.name"),
                    format!(
                        "duplicate name {:?} (object and region names share one namespace)",
                        r.name
                    ),
                ));
            }
            validate_pose(&r.pose, &format!("{f}.pose"))?;
            for (a, s) in r.size.iter().enumerate() {
                positive(*s, &format!("{f}.size[{a}]"))?;
            }
        }
    }
    validate_mjcf(scene, base_dir)?;
    validate_target(&scene.target, base_dir)?;
    validate_candidates(&scene.candidates, scene)?;
    validate_params(&scene.params)
}

fn validate_object(obj: &Object, f: &str, base_dir: &Path) -> Result<(), SceneError> {
    if obj.name.trim().is_empty() {
        return Err(SceneError::new(format!("{f}.name"), "must not be empty"));
    }
    validate_pose(&obj.pose, &format!("{f}.pose"))?;
    validate_geometry(&obj.geometry, &format!("{f}.geometry"), base_dir)?;
    validate_physical(obj.mass, obj.density, obj.friction, obj.restitution, f)
}

/// An MJCF environment: an existing `.xml` file, and no `objects` beside it. A target that
/// is one of its bodies (`mjcf_body`) needs it, and takes its mass from the file.
fn validate_mjcf(scene: &Scene, base_dir: &Path) -> Result<(), SceneError> {
    if let Some(m) = &scene.mjcf {
        existing_file(base_dir, &m.file, "mjcf.file", &["xml"])?;
        if m.keyframe.as_ref().is_some_and(|k| k.trim().is_empty()) {
            return Err(SceneError::new(
                "mjcf.keyframe",
                "must not be empty (omit it for the initial configuration)",
            ));
        }
        if !scene.objects.is_empty() {
            return Err(SceneError::new(
                "objects",
                "give `objects` or an `mjcf` environment, not both",
            ));
        }
    }
    let t = &scene.target;
    if let Geometry::MjcfBody { body } = &t.geometry {
        if scene.mjcf.is_none() {
            return Err(SceneError::new(
                "target.geometry",
                "`mjcf_body` names a body of the scene's MJCF environment, but the scene has no `mjcf`",
            ));
        }
        if body.trim().is_empty() {
            return Err(SceneError::new("target.geometry.body", "must not be empty"));
        }
        if t.mass.is_some() || t.density.is_some() {
            return Err(SceneError::new(
                if t.mass.is_some() {
                    "target.mass"
                } else {
                    "target.density"
                },
                "an `mjcf_body` target takes its mass and inertia from the MJCF file; remove this field",
            ));
        }
    }
    Ok(())
}

fn validate_target(t: &Target, base_dir: &Path) -> Result<(), SceneError> {
    if !matches!(t.geometry, Geometry::MjcfBody { .. }) {
        validate_geometry(&t.geometry, "target.geometry", base_dir)?;
    }
    validate_physical(t.mass, t.density, t.friction, t.restitution, "target")?;
    if t.orientations.is_empty() {
        return Err(SceneError::new(
            "target.orientations",
            "needs at least one orientation",
        ));
    }
    for (i, o) in t.orientations.iter().enumerate() {
        validate_orientation(o, &format!("target.orientations[{i}]"))?;
    }
    if let Some(crate::scene::Symmetry::Axial { axis }) = &t.symmetry {
        let n = axis.iter().map(|x| x * x).sum::<f64>().sqrt();
        if !n.is_finite() || n < 1e-9 {
            return Err(SceneError::new(
                "target.symmetry.axis",
                format!("must be a finite, non-zero vector, got {axis:?}"),
            ));
        }
    }
    Ok(())
}

fn validate_physical(
    mass: Option<f64>,
    density: Option<f64>,
    friction: Option<f64>,
    restitution: Option<f64>,
    f: &str,
) -> Result<(), SceneError> {
    if mass.is_some() && density.is_some() {
        return Err(SceneError::new(
            format!("{f}.mass"),
            "give mass or density, not both",
        ));
    }
    if let Some(m) = mass {
        positive(m, &format!("{f}.mass"))?;
    }
    if let Some(d) = density {
        positive(d, &format!("{f}.density"))?;
    }
    if let Some(mu) = friction {
        finite(mu, &format!("{f}.friction"))?;
        if mu < 0.0 {
            return Err(SceneError::new(
                format!("{f}.friction"),
                format!("must be >= 0, got {mu}"),
            ));
        }
    }
    if let Some(e) = restitution {
        finite(e, &format!("{f}.restitution"))?;
        if !(0.0..=1.0).contains(&e) {
            return Err(SceneError::new(
                format!("{f}.restitution"),
                format!("must be in [0, 1], got {e}"),
            ));
        }
    }
    Ok(())
}

/// Checks a pose: finite, a non-zero quaternion, not both orientation forms.
pub(crate) fn validate_pose(p: &PoseSpec, f: &str) -> Result<(), SceneError> {
    finite_arr(&p.position, &format!("{f}.position"))?;
    rotation_forms(p.quaternion, p.rpy_deg, f)
}

fn validate_orientation(o: &OrientationSpec, f: &str) -> Result<(), SceneError> {
    rotation_forms(o.quaternion, o.rpy_deg, f)
}

fn rotation_forms(q: Option<[f64; 4]>, rpy: Option<[f64; 3]>, f: &str) -> Result<(), SceneError> {
    if q.is_some() && rpy.is_some() {
        return Err(SceneError::new(
            format!("{f}.quaternion"),
            "give quaternion or rpy_deg, not both",
        ));
    }
    if let Some(q) = q {
        let fq = format!("{f}.quaternion");
        finite_arr(&q, &fq)?;
        if crate::math::quat_from_wxyz(q).is_none() {
            return Err(SceneError::new(
                fq,
                "quaternion [w, x, y, z] must not be zero",
            ));
        }
    }
    if let Some(r) = rpy {
        finite_arr(&r, &format!("{f}.rpy_deg"))?;
    }
    Ok(())
}

fn validate_geometry(g: &Geometry, f: &str, base_dir: &Path) -> Result<(), SceneError> {
    match g {
        Geometry::Box { size } => {
            for (k, s) in size.iter().enumerate() {
                positive(*s, &format!("{f}.size[{k}]"))?;
            }
        }
        Geometry::Sphere { radius } => positive(*radius, &format!("{f}.radius"))?,
        Geometry::Cylinder { radius, length } | Geometry::Capsule { radius, length } => {
            positive(*radius, &format!("{f}.radius"))?;
            positive(*length, &format!("{f}.length"))?;
        }
        Geometry::Mesh {
            file,
            scale,
            collision,
        } => {
            existing_file(base_dir, file, &format!("{f}.file"), &["obj", "stl"])?;
            for (k, s) in scale.iter().enumerate() {
                positive(*s, &format!("{f}.scale[{k}]"))?;
            }
            if let MeshCollision::Decompose {
                resolution,
                concavity,
                max_parts,
            } = collision
            {
                if *resolution < 8 {
                    return Err(SceneError::new(
                        format!("{f}.collision.resolution"),
                        format!("must be at least 8, got {resolution}"),
                    ));
                }
                positive(*concavity, &format!("{f}.collision.concavity"))?;
                if *max_parts == 0 {
                    return Err(SceneError::new(
                        format!("{f}.collision.max_parts"),
                        "must be at least 1",
                    ));
                }
            }
        }
        Geometry::Compound { parts } => {
            if parts.is_empty() {
                return Err(SceneError::new(format!("{f}.parts"), "must not be empty"));
            }
            for (i, p) in parts.iter().enumerate() {
                validate_pose(&p.pose, &format!("{f}.parts[{i}].pose"))?;
                validate_geometry(&p.geometry, &format!("{f}.parts[{i}].geometry"), base_dir)?;
            }
        }
        Geometry::Urdf { file } => {
            existing_file(base_dir, file, &format!("{f}.file"), &["urdf"])?;
        }
        Geometry::MjcfBody { .. } => {
            return Err(SceneError::new(
                f,
                "`mjcf_body` geometry is only for `target.geometry` (with an `mjcf` environment)",
            ));
        }
    }
    Ok(())
}

fn existing_file(base: &Path, file: &Path, f: &str, exts: &[&str]) -> Result<(), SceneError> {
    let ext = file
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    if !exts.contains(&ext.as_str()) {
        return Err(SceneError::new(
            f,
            format!(
                "{}: unsupported file type, expected one of: {}",
                file.display(),
                exts.join(", ")
            ),
        ));
    }
    let full = base.join(file);
    if !full.is_file() {
        return Err(SceneError::new(
            f,
            format!("file not found: {}", full.display()),
        ));
    }
    Ok(())
}

fn validate_candidates(c: &CandidateSpec, scene: &Scene) -> Result<(), SceneError> {
    let given = [c.points.is_some(), c.grid.is_some(), c.on.is_some()]
        .iter()
        .filter(|b| **b)
        .count();
    if given != 1 {
        return Err(SceneError::new(
            "candidates",
            "give exactly one of `points`, `grid` or `on`",
        ));
    }
    if let Some(points) = &c.points {
        if points.is_empty() {
            return Err(SceneError::new(
                "candidates.points",
                "empty candidate set: give at least one point",
            ));
        }
        for (i, p) in points.iter().enumerate() {
            finite_arr(p, &format!("candidates.points[{i}]"))?;
        }
    }
    if let Some(g) = &c.grid {
        finite_arr(&g.min, "candidates.grid.min")?;
        finite_arr(&g.max, "candidates.grid.max")?;
        positive(g.spacing, "candidates.grid.spacing")?;
        for k in 0..3 {
            if g.max[k] < g.min[k] {
                return Err(SceneError::new(
                    format!("candidates.grid.max[{k}]"),
                    format!("max {} is below min {}", g.max[k], g.min[k]),
                ));
            }
        }
        let n: f64 = (0..3)
            .map(|k| ((g.max[k] - g.min[k]) / g.spacing).floor() + 1.0)
            .product();
        if n > 1.0e6 {
            return Err(SceneError::new(
                "candidates.grid.spacing",
                format!("grid would have {n:.0} points; the limit is 1e6"),
            ));
        }
    }
    if let Some(on) = &c.on {
        if on.is_empty() {
            return Err(SceneError::new(
                "candidates.on",
                "empty candidate set: name at least one object",
            ));
        }
        // MJCF bodies are only known once the file is compiled (checked when the scene is prepared).
        for (i, name) in on.iter().enumerate().filter(|_| scene.mjcf.is_none()) {
            if !scene.objects.iter().any(|o| &o.name == name) {
                return Err(SceneError::new(
                    format!("candidates.on[{i}]"),
                    format!("unknown object {name:?}"),
                ));
            }
        }
    } else if c.spacing.is_some() {
        return Err(SceneError::new(
            "candidates.spacing",
            "`spacing` applies to `on` only (a grid has its own spacing)",
        ));
    }
    if let Some(s) = c.spacing {
        positive(s, "candidates.spacing")?;
    }
    if let Some(yaws) = &c.yaw_deg {
        if yaws.is_empty() {
            return Err(SceneError::new(
                "candidates.yaw_deg",
                "empty candidate set: give at least one yaw (or leave the field out)",
            ));
        }
        for (i, y) in yaws.iter().enumerate() {
            finite(*y, &format!("candidates.yaw_deg[{i}]"))?;
        }
    }
    Ok(())
}

fn validate_params(p: &Params) -> Result<(), SceneError> {
    positive(p.timestep, "params.timestep")?;
    if p.timestep > 0.05 {
        return Err(SceneError::new(
            "params.timestep",
            format!(
                "{} s is too coarse for contact; use at most 0.05",
                p.timestep
            ),
        ));
    }
    positive(p.sample_interval, "params.sample_interval")?;
    if p.sample_interval < p.timestep {
        return Err(SceneError::new(
            "params.sample_interval",
            "must be at least one timestep",
        ));
    }
    positive(p.settle_time, "params.settle_time")?;
    positive(p.perturbation.duration, "params.perturbation.duration")?;
    non_negative(p.perturbation.linear, "params.perturbation.linear")?;
    non_negative(p.perturbation.angular, "params.perturbation.angular")?;
    positive(p.rest_linear, "params.rest_linear")?;
    positive(p.rest_angular, "params.rest_angular")?;
    positive(p.rest_time, "params.rest_time")?;
    match &p.criterion {
        Criterion::PoseDrift {
            max_tilt_deg,
            max_drift,
        } => {
            positive(*max_tilt_deg, "params.criterion.max_tilt_deg")?;
            positive(*max_drift, "params.criterion.max_drift")?;
        }
        Criterion::SpotsPaper { sigma } => positive(*sigma, "params.criterion.sigma")?,
    }
    positive(p.placement.lift, "params.placement.lift")?;
    positive(p.placement.gap, "params.placement.gap")?;
    positive(p.placement.max_drop, "params.placement.max_drop")?;
    finite(p.beta, "params.beta")?;
    if !(0.0..=1.0).contains(&p.beta) {
        return Err(SceneError::new(
            "params.beta",
            format!("must be in [0, 1], got {}", p.beta),
        ));
    }
    positive(p.receptacle_radius, "params.receptacle_radius")?;
    positive(p.kde_bandwidth, "params.kde_bandwidth")?;
    if p.samples == 0 {
        return Err(SceneError::new("params.samples", "must be at least 1"));
    }
    if p.confirmations > crate::rollout::MAX_CONFIRMATIONS {
        return Err(SceneError::new(
            "params.confirmations",
            format!(
                "must be at most {}, got {}",
                crate::rollout::MAX_CONFIRMATIONS,
                p.confirmations
            ),
        ));
    }
    let m = &p.mujoco;
    if m.iterations == 0 {
        return Err(SceneError::new(
            "params.mujoco.iterations",
            "must be at least 1",
        ));
    }
    if m.ls_iterations == 0 {
        return Err(SceneError::new(
            "params.mujoco.ls_iterations",
            "must be at least 1",
        ));
    }
    non_negative(m.tolerance, "params.mujoco.tolerance")?;
    positive(m.impratio, "params.mujoco.impratio")?;
    if let Some(tc) = m.contact_time_constant {
        positive(tc, "params.mujoco.contact_time_constant")?;
    }
    Ok(())
}

fn finite(v: f64, f: &str) -> Result<(), SceneError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(SceneError::new(
            f,
            format!("must be a finite number, got {v}"),
        ))
    }
}

fn finite_arr(v: &[f64], f: &str) -> Result<(), SceneError> {
    for (k, x) in v.iter().enumerate() {
        finite(*x, &format!("{f}[{k}]"))?;
    }
    Ok(())
}

fn positive(v: f64, f: &str) -> Result<(), SceneError> {
    finite(v, f)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(SceneError::new(f, format!("must be positive, got {v}")))
    }
}

fn non_negative(v: f64, f: &str) -> Result<(), SceneError> {
    finite(v, f)?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(SceneError::new(f, format!("must be >= 0, got {v}")))
    }
}
