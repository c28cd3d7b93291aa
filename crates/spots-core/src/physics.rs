//! The physics backend trait: what an engine must do for SPOTS, and nothing more.
//!
//! A backend builds a [`PhysicsWorld`] once per scene (the static environment and the
//! target's collider). The world hands out [`TargetSim`]s, one per worker thread, each
//! reset per rollout. All SPOTS semantics (placement, perturbations, criteria, early exit)
//! live above this trait in [`crate::rollout`], so every engine is judged by the same code.
//!
//! Implementing it for another engine takes four methods: build the world, make a sim,
//! reset it to a target pose, and step it (plus velocity kicks and a state read-out).

use std::path::Path;

use crate::error::{BackendError, SceneError};
use crate::math::{DVec3, Pose};
use crate::prepare::{Body, PreparedScene};

/// The target's state read out of a simulation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyState {
    /// Pose of the target's frame (not its centre of mass) in the world.
    pub pose: Pose,
    /// Linear velocity of the centre of mass, m/s, world frame.
    pub linvel: DVec3,
    /// Angular velocity, rad/s, world frame.
    pub angvel: DVec3,
}

/// A physics engine able to simulate SPOTS scenes.
pub trait PhysicsBackend: Send + Sync {
    /// Short name, e.g. `"rapier"`.
    fn name(&self) -> &'static str;

    /// Builds the world once: the static environment, loose objects and the target collider.
    ///
    /// # Errors
    /// When the scene cannot be expressed in this engine.
    fn build_world(&self, scene: &PreparedScene) -> Result<Box<dyn PhysicsWorld>, BackendError>;

    /// Reads an MJCF environment file into bodies of convex parts, for candidate generation
    /// and placement (the simulation itself then uses the file). `target_body` names the
    /// file's body to place, if the target is one; `keyframe` the file's `<key>` whose
    /// configuration the world is read at (`mjcf.keyframe`; `None`: the initial one). The
    /// default says that this backend cannot read MJCF.
    ///
    /// # Errors
    /// A [`SceneError`] (bad input, exit code 2): an unreadable file, unsupported elements,
    /// an unknown keyframe, or a backend that cannot read MJCF.
    fn import_mjcf(
        &self,
        file: &Path,
        target_body: Option<&str>,
        keyframe: Option<&str>,
    ) -> Result<MjcfImport, SceneError> {
        let _ = (target_body, keyframe);
        Err(SceneError::new(
            "mjcf",
            format!(
                "the environment is an MJCF file ({}), which the {} backend cannot read: \
                 use the mujoco backend",
                file.display(),
                self.name()
            ),
        ))
    }
}

/// The bodies a backend read out of an MJCF environment (see [`PhysicsBackend::import_mjcf`]).
#[derive(Clone, Debug)]
pub struct MjcfImport {
    /// Bodies welded to the world and articulated bodies (held at the world's configuration),
    /// with their world poses.
    pub fixed: Vec<Body>,
    /// Bodies with a free joint (other than the target), at their initial poses.
    pub loose: Vec<Body>,
    /// The body to place, in its own frame, when the scene named one.
    pub target: Option<Body>,
}

/// A built world, shared read-only by all worker threads.
pub trait PhysicsWorld: Send + Sync {
    /// The physics timestep in seconds.
    fn timestep(&self) -> f64;

    /// A fresh simulation state for one worker. It is reset before every rollout.
    ///
    /// # Errors
    /// When the engine cannot allocate a simulation.
    fn new_sim(&self) -> Result<Box<dyn TargetSim + '_>, BackendError>;
}

/// Per-worker simulation state of one rollout at a time.
pub trait TargetSim {
    /// Resets to the scene's initial state with the target at `pose`, at rest, time zero.
    /// After a reset, the same calls must give the same results (determinism).
    fn reset(&mut self, pose: &Pose);

    /// Advances `n` timesteps.
    ///
    /// # Errors
    /// When the engine reports a failure (e.g. a diverged state).
    fn step(&mut self, n: usize) -> Result<(), BackendError>;

    /// Adds a velocity change to the target (linear at the centre of mass, m/s; angular,
    /// rad/s; both world frame). Backends apply it as the impulse `m * dv`, `I * dw`.
    fn kick(&mut self, dv: DVec3, dw: DVec3);

    /// The target's current state.
    fn target_state(&self) -> BodyState;
}
