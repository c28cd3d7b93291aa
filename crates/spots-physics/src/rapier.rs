//! The rapier3d backend (for speed).
//!
//! The static environment is one fixed collider whose shape is the scene's shared static
//! compound (an `Arc`, built once with its BVH); each rollout clones a tiny template world
//! (that collider, any loose bodies, the target) so it only pays for the moving bodies.
//! Mass properties come from `spots-core` (the same numbers MuJoCo gets), friction combines
//! with the max rule (MuJoCo's), and gravity is -9.81 m/s² along z.
//!
//! Four contact-model choices make verdicts follow statics on ordinary geometry (see
//! `docs/physics-truth.md` for the cases and what each costs):
//!
//! * **A 5 mm contact prediction distance** ([`PREDICTION_DISTANCE`]; this rapier's default is
//!   2 cm). rapier clusters the manifolds of a collider pair whose normals agree and keeps
//!   four points by spread, counting points up to the prediction distance apart: a block on
//!   a 1 cm board lying on the floor kept the floor's non-touching points and never came to
//!   rest. (Turning clustering off fixes that too, at three times the cost on a dish rack.)
//! * **Coulomb friction** per contact point instead of rapier's default simplified model (one
//!   friction force at the points' centroid plus a twist constraint): with a predicted,
//!   non-touching point in the average, that model held a lying cylinder up with its centre
//!   of mass centimetres past the end of its rails.
//! * **Capsules of moving bodies as a cylinder and two balls** (the same solid): lying along
//!   a rail's top edge, rapier's capsule contacts let a capsule whose centre of mass was over
//!   the rails tip 4 to 20 degrees; the cylinder's and balls' contacts hold it.
//! * **Face helpers on hulls.** parry reports only the first four vertices of a hull face as
//!   its contact feature, so the 32-gon base of a faceted can became a sliver at one side of
//!   the rim and the can rocked for ever. A moving body's hulls report such a face by four
//!   vertices spread around it, one of them nearest the contact ([`SpreadHull`], no extra
//!   cost); the fixed environment's hulls get helper slabs, at most 5 mm thick just inside
//!   each such face, that cover it with strips of quads (a box near the rim of a round table
//!   top needs more than one quad). None of this changes the surface or the mass (colliders
//!   have density 0; mass properties come from `spots-core`).

use rapier3d::parry::bounding_volume::{Aabb, BoundingSphere};
use rapier3d::parry::math::Real;
use rapier3d::parry::query::{PointProjection, PointQuery, Ray, RayCast, RayIntersection};
use rapier3d::parry::shape::{
    ConvexPolyhedron, FeatureId, PackedFeatureId, PolygonalFeature, PolygonalFeatureMap, Shape,
    ShapeType, SupportMap, TypedShape,
};
use rapier3d::prelude::*;

use spots_core::BackendError;
use spots_core::geometry::{MassProps, parry_compound, to_ppose, to_pvec};
use spots_core::math::{DQuat, DVec3, Pose};
use spots_core::physics::{
    BodyState, LaneSim, PhysicsBackend, PhysicsWorld, SimSnapshot, TargetSim,
};
use spots_core::prepare::{Body, PreparedScene};

/// Contact prediction distance of the rapier backend, metres (see the module docs): contacts
/// are tracked from this far apart, enough for the 2 mm a target falls in one step at 0.5 m/s.
pub const PREDICTION_DISTANCE: f32 = 0.005;

/// Solver settings of the rapier backend.
#[derive(Clone, Debug, PartialEq)]
pub struct RapierOptions {
    /// Solver iterations per step (rapier's default is 4).
    pub solver_iterations: usize,
}

impl Default for RapierOptions {
    fn default() -> Self {
        Self {
            solver_iterations: 4,
        }
    }
}

/// The rapier3d backend.
///
/// # Example
/// ```no_run
/// use spots_physics::RapierBackend;
/// let src = spots_core::load_scene("assets/scenes/dish_rack_medium.json".as_ref()).unwrap();
/// let run = spots_core::verify(&src, &RapierBackend::default(), &Default::default(), &|_| {}).unwrap();
/// println!("{} stable of {}", run.result.stats.stable, run.result.stats.tested);
/// ```
#[derive(Clone, Debug, Default)]
pub struct RapierBackend {
    /// Solver settings.
    pub options: RapierOptions,
}

impl PhysicsBackend for RapierBackend {
    fn name(&self) -> &'static str {
        "rapier"
    }

    fn build_world(&self, scene: &PreparedScene) -> Result<Box<dyn PhysicsWorld>, BackendError> {
        let dt = scene.params.timestep;
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let env = bodies.insert(RigidBodyBuilder::fixed());
        // The environment: one fixed collider over the shared static compound.
        let (friction, restitution) = env_material(scene);
        colliders.insert_with_parent(
            ColliderBuilder::new(contact_shape(&scene.static_shape, true))
                .friction(friction as f32)
                .restitution(restitution as f32)
                .friction_combine_rule(CoefficientCombineRule::Max)
                .restitution_combine_rule(CoefficientCombineRule::Max),
            env,
            &mut bodies,
        );
        for b in &scene.loose {
            insert_dynamic(&mut bodies, &mut colliders, b, &b.pose);
        }
        // Lanes need a world of the environment alone: loose objects would be shared.
        let lanes = scene.loose.is_empty().then(|| {
            let (target, collider) = dynamic_parts(&scene.target, &Pose::IDENTITY);
            LaneTemplate {
                bodies: bodies.clone(),
                colliders: colliders.clone(),
                target,
                collider: collider.collision_groups(LANE_GROUPS).build(),
            }
        });
        let target = insert_dynamic(&mut bodies, &mut colliders, &scene.target, &Pose::IDENTITY);
        let mut params = IntegrationParameters {
            dt: dt as f32,
            ..IntegrationParameters::default()
        };
        params.num_solver_iterations = self.options.solver_iterations.max(1);
        // See the module docs: the defaults let non-touching predicted points carry load.
        params.normalized_prediction_distance = PREDICTION_DISTANCE;
        params.friction_model = FrictionModel::Coulomb;
        Ok(Box::new(RapierWorld {
            dt,
            params,
            bodies,
            colliders,
            target,
            lanes,
        }))
    }
}

fn env_material(scene: &PreparedScene) -> (f64, f64) {
    // All fixed bodies share one collider; take the largest friction and restitution among
    // them, which under the max combine rule is what each contact would get anyway for the
    // most grippy surface. Scenes with mixed materials can make the furniture loose or
    // split it; the doc says so.
    let f = scene.fixed.iter().map(|b| b.friction).fold(0.0, f64::max);
    let r = scene
        .fixed
        .iter()
        .map(|b| b.restitution)
        .fold(0.0, f64::max);
    (f, r)
}

fn mass_properties(m: &MassProps) -> MassProperties {
    let i = m.inertia;
    let mat = glam::Mat3::from_cols_array(&i.to_cols_array().map(|x| x as f32));
    MassProperties::with_inertia_matrix(to_pvec(m.com), m.mass as f32, mat)
}

fn insert_dynamic(
    bodies: &mut RigidBodySet,
    colliders: &mut ColliderSet,
    b: &Body,
    pose: &Pose,
) -> RigidBodyHandle {
    let (body, collider) = dynamic_parts(b, pose);
    let h = bodies.insert(body);
    colliders.insert_with_parent(collider, h, bodies);
    h
}

/// A moving body at `pose` and its collider.
fn dynamic_parts(b: &Body, pose: &Pose) -> (RigidBody, ColliderBuilder) {
    let body = RigidBodyBuilder::dynamic()
        .pose(to_ppose(pose))
        .additional_mass_properties(mass_properties(&b.mass))
        .can_sleep(false)
        .build();
    let collider = ColliderBuilder::new(contact_shape(&parry_compound(&b.parts), false))
        .density(0.0)
        .friction(b.friction as f32)
        .restitution(b.restitution as f32)
        .friction_combine_rule(CoefficientCombineRule::Max)
        .restitution_combine_rule(CoefficientCombineRule::Max);
    (body, collider)
}

/// Collision groups of a lane's target: it touches the environment (every group) and no
/// other lane's target.
const LANE_GROUPS: InteractionGroups =
    InteractionGroups::new(Group::GROUP_2, Group::GROUP_1, InteractionTestMode::And);

/// The environment alone, and the target to put in it once per lane ([`LaneSim`]).
struct LaneTemplate {
    bodies: RigidBodySet,
    colliders: ColliderSet,
    target: RigidBody,
    collider: Collider,
}

/// `shape` (a compound) with its contacts mended (see the module docs): on the fixed
/// environment (`fixed`) helper slabs covering each hull face of more than four vertices; on
/// a moving body its hulls with such faces become [`SpreadHull`]s and its capsules a
/// cylinder and two balls.
fn contact_shape(shape: &SharedShape, fixed: bool) -> SharedShape {
    let Some(c) = shape.as_compound() else {
        return shape.clone();
    };
    let mut parts: Vec<(rapier3d::parry::math::Pose, SharedShape)> = Vec::new();
    let mut changed = false;
    for (pose, s) in c.shapes() {
        if let (false, Some(cap)) = (fixed, s.as_capsule()) {
            // The same solid as a cylinder and two balls: rapier's contacts of a capsule
            // lying along a box's edge tilted it 4 to 20 degrees where a cylinder stays.
            let (a, b) = (cap.segment.a, cap.segment.b);
            let axis = b - a;
            let ball_at = |p| rapier3d::parry::math::Pose::from_parts(p, Default::default());
            parts.push((*pose * ball_at(a), SharedShape::ball(cap.radius)));
            if axis.length() > 1e-6 {
                let along =
                    rapier3d::parry::math::Rotation::from_rotation_arc(Vector::Y, axis.normalize());
                let mid = rapier3d::parry::math::Pose::from_parts((a + b) / 2.0, along);
                let half = axis.length() / 2.0;
                parts.push((*pose * mid, SharedShape::cylinder(half, cap.radius)));
                parts.push((*pose * ball_at(b), SharedShape::ball(cap.radius)));
            }
            changed = true;
            continue;
        }
        match s.as_convex_polyhedron() {
            Some(h) if !fixed && has_wide_face(h) => {
                parts.push((*pose, SharedShape::new(SpreadHull(h.clone()))));
                changed = true;
            }
            Some(h) if fixed => {
                parts.push((*pose, s.clone()));
                for extra in face_helpers(h) {
                    parts.push((*pose, extra));
                    changed = true;
                }
            }
            _ => parts.push((*pose, s.clone())),
        }
    }
    if changed {
        SharedShape::compound(parts)
    } else {
        shape.clone()
    }
}

/// Whether a hull has a face of more than four vertices.
fn has_wide_face(h: &ConvexPolyhedron) -> bool {
    h.faces().iter().any(|f| f.num_vertices_or_edges > 4)
}

/// Helper hulls inside `h` that cover each of its faces of more than four vertices with
/// strips of quads (vertex pairs from both ends inwards), each a slab at most 5 mm thick
/// just inside the face.
fn face_helpers(h: &ConvexPolyhedron) -> Vec<SharedShape> {
    /// Thickness (m) of a face's helper slabs, at most.
    const SLAB: f32 = 0.005;
    let pts = h.points();
    let centroid = pts.iter().copied().sum::<Vector>() / pts.len() as f32;
    let mut out = Vec::new();
    for face in h.faces() {
        let k = face.num_vertices_or_edges as usize;
        if k <= 4 {
            continue;
        }
        let i1 = face.first_vertex_or_edge as usize;
        let poly: Vec<Vector> = h.vertices_adj_to_face()[i1..i1 + k]
            .iter()
            .map(|&v| pts[v as usize])
            .collect();
        let fc = poly.iter().copied().sum::<Vector>() / k as f32;
        let depth = SLAB.min(0.25 * (fc - centroid).dot(face.normal).abs());
        let (mut a, mut b) = (0, k - 1);
        while b > a + 1 {
            let mut q = vec![poly[a], poly[a + 1]];
            if b - 1 > a + 1 {
                q.push(poly[b - 1]);
            }
            q.push(poly[b]);
            let inner: Vec<Vector> = q
                .iter()
                .map(|p| *p + (fc - *p) * 0.05 - face.normal * depth)
                .collect();
            q.extend(inner);
            if let Some(s) = SharedShape::convex_hull(&q) {
                out.push(s);
            }
            a += 1;
            b -= 1;
        }
    }
    out
}

/// A moving body's convex hull whose faces of more than four vertices are reported, as
/// contact features, by four vertices spread around the face (every quarter of its
/// vertices, starting from the one nearest the contact point) instead of parry's first
/// four consecutive ones (a sliver at one side of the face). Everything else is the hull's.
/// parry's contact generator asks every shape for its feature through
/// `PolygonalFeatureMap`, so this costs nothing over the plain hull.
#[derive(Clone, Debug)]
struct SpreadHull(ConvexPolyhedron);

impl SpreadHull {
    fn feature(&self, dir: Vector, hint: Option<Vector>, out: &mut PolygonalFeature) {
        let h = &self.0;
        let faces = h.faces();
        let best = faces
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.normal.dot(dir).total_cmp(&b.1.normal.dot(dir)));
        let Some((fid, face)) = best.filter(|(_, f)| f.num_vertices_or_edges > 4) else {
            h.local_support_feature(dir, out);
            return;
        };
        let k = face.num_vertices_or_edges as usize;
        let i1 = face.first_vertex_or_edge as usize;
        let vids = &h.vertices_adj_to_face()[i1..i1 + k];
        let eids = &h.edges_adj_to_face()[i1..i1 + k];
        let pts = h.points();
        let start = hint.map_or(0, |p| {
            (0..k)
                .min_by(|&a, &b| {
                    (pts[vids[a] as usize] - p)
                        .length_squared()
                        .total_cmp(&(pts[vids[b] as usize] - p).length_squared())
                })
                .unwrap_or(0)
        });
        for j in 0..4 {
            let i = (start + j * k / 4) % k;
            out.vertices[j] = pts[vids[i] as usize];
            out.vids[j] = PackedFeatureId::vertex(vids[i]);
            out.eids[j] = PackedFeatureId::edge(eids[i]);
        }
        out.fid = PackedFeatureId::face(fid as u32);
        out.num_vertices = 4;
    }
}

impl SupportMap for SpreadHull {
    fn local_support_point(&self, dir: Vector) -> Vector {
        self.0.local_support_point(dir)
    }
}

impl PolygonalFeatureMap for SpreadHull {
    fn local_support_feature(&self, dir: Vector, out: &mut PolygonalFeature) {
        self.feature(dir, None, out);
    }

    fn local_support_feature_toward(&self, dir: Vector, hint: Vector, out: &mut PolygonalFeature) {
        self.feature(dir, Some(hint), out);
    }

    fn is_convex_polyhedron(&self) -> bool {
        true
    }
}

impl RayCast for SpreadHull {
    fn cast_local_ray_and_get_normal(
        &self,
        ray: &Ray,
        max_time_of_impact: Real,
        solid: bool,
    ) -> Option<RayIntersection> {
        self.0
            .cast_local_ray_and_get_normal(ray, max_time_of_impact, solid)
    }
}

impl PointQuery for SpreadHull {
    fn project_local_point(&self, point: Vector, solid: bool) -> PointProjection {
        self.0.project_local_point(point, solid)
    }

    fn project_local_point_and_get_feature(&self, point: Vector) -> (PointProjection, FeatureId) {
        self.0.project_local_point_and_get_feature(point)
    }
}

impl Shape for SpreadHull {
    fn compute_local_aabb(&self) -> Aabb {
        self.0.compute_local_aabb()
    }
    fn compute_local_bounding_sphere(&self) -> BoundingSphere {
        self.0.compute_local_bounding_sphere()
    }
    fn clone_dyn(&self) -> Box<dyn Shape> {
        Box::new(self.clone())
    }
    fn scale_dyn(&self, scale: Vector, _num_subdivisions: u32) -> Option<Box<dyn Shape>> {
        Some(Box::new(SpreadHull(self.0.clone().scaled(scale)?)))
    }
    fn mass_properties(&self, density: Real) -> MassProperties {
        self.0.mass_properties(density)
    }
    fn is_convex(&self) -> bool {
        true
    }
    fn shape_type(&self) -> ShapeType {
        ShapeType::Custom
    }
    fn as_typed_shape(&self) -> TypedShape<'_> {
        TypedShape::Custom(self)
    }
    fn ccd_thickness(&self) -> Real {
        self.0.ccd_thickness()
    }
    fn ccd_angular_thickness(&self) -> Real {
        self.0.ccd_angular_thickness()
    }
    fn as_support_map(&self) -> Option<&dyn SupportMap> {
        Some(self)
    }
    fn as_polygonal_feature_map(&self) -> Option<(&dyn PolygonalFeatureMap, Real)> {
        Some((self, 0.0))
    }
}

struct RapierWorld {
    dt: f64,
    params: IntegrationParameters,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    target: RigidBodyHandle,
    /// `None` when the scene has loose objects.
    lanes: Option<LaneTemplate>,
}

impl PhysicsWorld for RapierWorld {
    fn timestep(&self) -> f64 {
        self.dt
    }

    fn new_sim(&self) -> Result<Box<dyn TargetSim + '_>, BackendError> {
        Ok(Box::new(RapierSim {
            world: self,
            pipeline: PhysicsPipeline::new(),
            state: None,
        }))
    }

    fn new_lanes(&self) -> Result<Option<Box<dyn LaneSim + '_>>, BackendError> {
        Ok(self.lanes.as_ref().map(|template| {
            Box::new(RapierLanes {
                world: self,
                template,
                pipeline: PhysicsPipeline::new(),
                state: None,
                lanes: Vec::new(),
            }) as Box<dyn LaneSim + '_>
        }))
    }
}

/// A [`SimState`] copied by [`TargetSim::snapshot`], with the address of the world it
/// belongs to (handles are only valid there).
struct RapierSnapshot {
    world: usize,
    state: SimState,
}

/// Everything a rollout changes, apart from the pipeline (workspace buffers only, which a
/// fresh one replaces on every reset and restore).
#[derive(Clone)]
struct SimState {
    islands: IslandManager,
    broad_phase: DefaultBroadPhase,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
    /// Bodies whose state went non-finite. rapier puts such a body back at its last finite
    /// pose, at rest, and disables it; SPOTS must see a diverged rollout, not a body at rest.
    diverged: Vec<RigidBodyHandle>,
}

impl SimState {
    /// A fresh state of `bodies` and `colliders`.
    fn new(bodies: RigidBodySet, colliders: ColliderSet) -> Self {
        Self {
            islands: IslandManager::new(),
            broad_phase: DefaultBroadPhase::default(),
            narrow_phase: NarrowPhase::new(),
            bodies,
            colliders,
            impulse_joints: ImpulseJointSet::new(),
            multibody_joints: MultibodyJointSet::new(),
            soft_bodies: SoftBodySet::new(),
            ccd: CCDSolver::new(),
            diverged: Vec::new(),
        }
    }

    /// Advances `n` timesteps.
    fn step(&mut self, pipeline: &mut PhysicsPipeline, params: &IntegrationParameters, n: usize) {
        let gravity = Vector::new(0.0, 0.0, -9.81);
        for _ in 0..n {
            pipeline.step(
                gravity,
                params,
                &mut self.islands,
                &mut self.broad_phase,
                &mut self.narrow_phase,
                &mut self.bodies,
                &mut self.colliders,
                &mut self.impulse_joints,
                &mut self.multibody_joints,
                &mut self.soft_bodies,
                &mut self.ccd,
                &(),
                &(),
            );
            let q = pipeline.quarantine();
            if !q.is_empty() {
                let parents = q
                    .colliders()
                    .iter()
                    .filter_map(|c| self.colliders.get(*c)?.parent());
                self.diverged
                    .extend(q.bodies().iter().copied().chain(parents));
            }
        }
    }

    /// [`SimState::step`] on `state`, which a reset must have made.
    fn step_some(
        state: &mut Option<Self>,
        pipeline: &mut PhysicsPipeline,
        params: &IntegrationParameters,
        n: usize,
    ) -> Result<(), BackendError> {
        let s = state
            .as_mut()
            .ok_or_else(|| BackendError::new("rapier", "step before reset"))?;
        s.step(pipeline, params, n);
        Ok(())
    }

    /// Adds a velocity change to body `h`.
    fn kick(&mut self, h: RigidBodyHandle, dv: DVec3, dw: DVec3) {
        if let Some(t) = self.bodies.get_mut(h) {
            let v = t.linvel() + to_pvec(dv);
            let w = t.angvel() + to_pvec(dw);
            t.set_linvel(v, true);
            t.set_angvel(w, true);
        }
    }
}

/// Body `h`'s state in `state`; NaN velocities (which end a rollout as diverged) when there
/// is no such body, or when its state went non-finite.
fn body_state(state: Option<&SimState>, h: Option<RigidBodyHandle>) -> BodyState {
    let live = state.zip(h).filter(|(s, h)| !s.diverged.contains(h));
    let Some(t) = live.and_then(|(s, h)| s.bodies.get(h)) else {
        return BodyState {
            pose: Pose::IDENTITY,
            linvel: DVec3::NAN,
            angvel: DVec3::NAN,
        };
    };
    let p = t.position();
    let q = p.rotation;
    let v = |x: Vector| DVec3::new(f64::from(x.x), f64::from(x.y), f64::from(x.z));
    BodyState {
        pose: Pose::new(
            v(p.translation),
            DQuat::from_xyzw(
                f64::from(q.x),
                f64::from(q.y),
                f64::from(q.z),
                f64::from(q.w),
            )
            .normalize(),
        ),
        linvel: v(t.linvel()),
        angvel: v(t.angvel()),
    }
}

/// Several targets in one world of the environment ([`LaneSim`]).
struct RapierLanes<'w> {
    world: &'w RapierWorld,
    template: &'w LaneTemplate,
    pipeline: PhysicsPipeline,
    state: Option<SimState>,
    /// Each lane's target, until it is retired.
    lanes: Vec<Option<RigidBodyHandle>>,
}

impl LaneSim for RapierLanes<'_> {
    fn reset(&mut self, poses: &[Pose]) {
        let t = self.template;
        let mut bodies = t.bodies.clone();
        let mut colliders = t.colliders.clone();
        self.lanes = poses
            .iter()
            .map(|pose| {
                let mut body = t.target.clone();
                body.set_position(to_ppose(pose), true);
                let h = bodies.insert(body);
                colliders.insert_with_parent(t.collider.clone(), h, &mut bodies);
                Some(h)
            })
            .collect();
        self.pipeline = PhysicsPipeline::new();
        self.state = Some(SimState::new(bodies, colliders));
    }

    fn step(&mut self, n: usize) -> Result<(), BackendError> {
        SimState::step_some(&mut self.state, &mut self.pipeline, &self.world.params, n)
    }

    fn kick(&mut self, lane: usize, dv: DVec3, dw: DVec3) {
        if let (Some(s), Some(Some(h))) = (self.state.as_mut(), self.lanes.get(lane)) {
            s.kick(*h, dv, dw);
        }
    }

    fn target_state(&self, lane: usize) -> BodyState {
        body_state(self.state.as_ref(), self.lanes.get(lane).copied().flatten())
    }

    fn retire(&mut self, lane: usize) {
        if let (Some(s), Some(slot)) = (self.state.as_mut(), self.lanes.get_mut(lane))
            && let Some(h) = slot.take()
        {
            s.bodies.remove(
                h,
                &mut s.islands,
                &mut s.colliders,
                &mut s.impulse_joints,
                &mut s.multibody_joints,
                &mut s.soft_bodies,
                true,
            );
        }
    }
}

struct RapierSim<'w> {
    world: &'w RapierWorld,
    pipeline: PhysicsPipeline,
    state: Option<SimState>,
}

impl TargetSim for RapierSim<'_> {
    fn reset(&mut self, pose: &Pose) {
        // A fresh copy of the template: same inputs, same results, whatever ran before.
        let mut bodies = self.world.bodies.clone();
        if let Some(t) = bodies.get_mut(self.world.target) {
            t.set_position(to_ppose(pose), true);
        }
        self.pipeline = PhysicsPipeline::new();
        self.state = Some(SimState::new(bodies, self.world.colliders.clone()));
    }

    fn snapshot(&self) -> Option<SimSnapshot> {
        let state = self.state.clone()?;
        Some(SimSnapshot(Box::new(RapierSnapshot {
            world: std::ptr::from_ref(self.world) as usize,
            state,
        })))
    }

    fn restore(&mut self, snapshot: &SimSnapshot) -> bool {
        match snapshot.0.downcast_ref::<RapierSnapshot>() {
            // Handles are only valid in the world they came from.
            Some(s)
                if s.world == std::ptr::from_ref(self.world) as usize
                    && s.state.bodies.len() == self.world.bodies.len()
                    && s.state.colliders.len() == self.world.colliders.len() =>
            {
                self.pipeline = PhysicsPipeline::new();
                self.state = Some(s.state.clone());
                true
            }
            _ => false,
        }
    }

    fn step(&mut self, n: usize) -> Result<(), BackendError> {
        SimState::step_some(&mut self.state, &mut self.pipeline, &self.world.params, n)
    }

    fn kick(&mut self, dv: DVec3, dw: DVec3) {
        if let Some(s) = self.state.as_mut() {
            s.kick(self.world.target, dv, dw);
        }
    }

    fn target_state(&self) -> BodyState {
        body_state(self.state.as_ref(), Some(self.world.target))
    }
}
