//! The MuJoCo backend (MuJoCo 3.17.0 through `mujoco-rs`), behind the `mujoco` feature.
//!
//! * **World.** A scene listed in `objects` becomes MJCF text ([`mjcf`]): every fixed body
//!   a static body whose convex parts are each their own geom, loose bodies and the target
//!   with free joints and explicit inertials from `spots-core`, friction per geom (MuJoCo
//!   combines with the max, as the rapier backend does), gravity -9.81 m/s² along z. An MJCF
//!   world (`scene.mjcf`) is the user's file, compiled as MuJoCo would, with the target
//!   attached to it unless it is one of the file's bodies. Its articulated bodies (robot
//!   arms, drawers, doors) are welded at the world's configuration, the initial one or the
//!   keyframe `mjcf.keyframe` ([`hold`]).
//! * **Threads.** One compiled [`MjModel`], shared read-only by every rayon worker; one
//!   `MjData` per worker ([`PhysicsWorld::new_sim`]), reset per rollout.
//! * **Options.** `params.timestep` and `params.mujoco` (integrator, cone, solver, iterations,
//!   tolerance, `impratio`, no-slip iterations, `multiccd`) replace the file's `<option>`, so
//!   every scene is simulated the same way; `docs/mujoco.md` says why the defaults are what
//!   they are. Auto-reset on divergence is off: a diverged rollout ends as `diverged`
//!   instead of silently restarting.
//!
//! Placement, perturbations, criteria and early exit are `spots-core`'s, as for rapier.

mod hold;
mod import;
pub mod mjcf;
mod sim;

use mujoco_rs::prelude::*;
use spots_core::physics::{MjcfImport, MjcfRequest, PhysicsBackend, PhysicsWorld};
use spots_core::prepare::PreparedScene;
use spots_core::scene::{MujocoCone, MujocoIntegrator, MujocoParams, MujocoSolver};
use spots_core::{BackendError, SceneError};

pub use sim::MujocoWorld;

/// The MuJoCo backend. Its settings are the scene's `params.timestep` and `params.mujoco`.
///
/// # Example
/// ```no_run
/// use spots_physics::MujocoBackend;
/// let src = spots_core::load_scene("assets/scenes/dish_rack_medium.json".as_ref()).unwrap();
/// let run = spots_core::verify(&src, &MujocoBackend, &Default::default(), &|_| {}).unwrap();
/// println!("{} stable of {}", run.result.stats.stable, run.result.stats.tested);
/// ```
#[derive(Clone, Copy, Debug, Default)]
pub struct MujocoBackend;

impl PhysicsBackend for MujocoBackend {
    fn name(&self) -> &'static str {
        "mujoco"
    }

    fn build_world(&self, scene: &PreparedScene) -> Result<Box<dyn PhysicsWorld>, BackendError> {
        // mujoco-rs unwraps names as UTF-8; the import checks the files first, and this
        // turns anything it missed into an error rather than a crash.
        spots_core::caught::catch(std::panic::AssertUnwindSafe(|| {
            Ok(Box::new(MujocoWorld::new(compile(scene)?)?) as Box<dyn PhysicsWorld>)
        }))
        .unwrap_or_else(|_| {
            Err(err(
                "building the MuJoCo model panicked (a bug in SPOTS or mujoco-rs; please report \
                 it with the scene)",
            ))
        })
    }

    fn import_mjcf(&self, request: &MjcfRequest<'_>) -> Result<MjcfImport, SceneError> {
        spots_core::caught::catch(std::panic::AssertUnwindSafe(|| import::import(request)))
            .unwrap_or_else(|_| {
                Err(SceneError::new(
                    "mjcf.file",
                    format!(
                        "{}: reading the model panicked inside mujoco-rs (a name or path it \
                         could not read; please report it with the file)",
                        request.file.display()
                    ),
                ))
            })
    }
}

fn err(message: impl Into<String>) -> BackendError {
    BackendError::new("mujoco", message)
}

/// A compiled model of a scene, with where its target is.
pub struct CompiledScene {
    /// The model, options applied.
    pub model: MjModel,
    /// Body id of the target.
    pub target_body: usize,
    /// The generated MJCF text, for scenes listed in `objects` (an MJCF world has the user's file).
    pub mjcf: Option<String>,
}

impl std::fmt::Debug for CompiledScene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CompiledScene")
            .field("target_body", &self.target_body)
            .finish_non_exhaustive()
    }
}

/// Compiles the MuJoCo model of a prepared scene (what [`MujocoBackend::build_world`] runs).
///
/// # Errors
/// MuJoCo's parse or compile message, or a target body that is not a free body.
pub fn compile(scene: &PreparedScene) -> Result<CompiledScene, BackendError> {
    let (mut model, target_name, text) = match &scene.mjcf {
        None => {
            let text = mjcf::scene_mjcf(scene, &scene.params.mujoco);
            let model = MjModel::from_xml_string(&text)
                .map_err(|e| err(format!("compiling the generated model: {e}")))?;
            (model, mjcf::TARGET_BODY.to_owned(), Some(text))
        }
        Some(src) => {
            // Made once when the file was read (`import`): copied, not compiled again.
            let sim = src
                .model
                .as_ref()
                .and_then(|m| m.get::<import::SimModel>())
                .ok_or_else(|| {
                    err(format!(
                        "{}: the MJCF world was not read by the MuJoCo backend (prepare the \
                         scene with PreparedScene::with_backend(&MujocoBackend))",
                        src.file.display()
                    ))
                })?;
            let mut model = sim.model.clone();
            if sim.attached {
                // The scene's target takes the contact time constant of the parameters the
                // world is built with now (the judge builds with its own).
                set_time_constant(
                    &mut model,
                    &sim.target_name,
                    mjcf::contact_time_constant(scene),
                )?;
            }
            (model, sim.target_name.clone(), None)
        }
    };
    apply_options(model.opt_mut(), scene.params.timestep, &scene.params.mujoco);
    let target_body = model
        .name_to_id(MjtObjBase::mjOBJ_BODY, &target_name)
        .ok_or_else(|| err(format!("the model has no body {target_name:?}")))?;
    Ok(CompiledScene {
        model,
        target_body,
        mjcf: text,
    })
}

/// Sets the contact time constant (`solref[0]`, s) of every geom of the body `body`.
fn set_time_constant(model: &mut MjModel, body: &str, tc: f64) -> Result<(), BackendError> {
    let id = model
        .name_to_id(MjtObjBase::mjOBJ_BODY, body)
        .ok_or_else(|| err(format!("the model has no body {body:?}")))?;
    let owner: Vec<bool> = model
        .geom_bodyid()
        .iter()
        .map(|b| usize::try_from(*b).is_ok_and(|b| b == id))
        .collect();
    for (g, solref) in model.geom_solref_mut().iter_mut().enumerate() {
        if owner[g] {
            solref[0] = tc;
        }
    }
    Ok(())
}

/// Sets SPOTS's simulation options on a model: the timestep, gravity -9.81 m/s² along z and
/// `params.mujoco`, with auto-reset off.
pub fn apply_options(opt: &mut MjOption, timestep: f64, p: &MujocoParams) {
    opt.timestep = timestep;
    opt.gravity = [0.0, 0.0, -9.81];
    opt.integrator = match p.integrator {
        MujocoIntegrator::Euler => MjtIntegrator::mjINT_EULER,
        MujocoIntegrator::Rk4 => MjtIntegrator::mjINT_RK4,
        MujocoIntegrator::Implicit => MjtIntegrator::mjINT_IMPLICIT,
        MujocoIntegrator::Implicitfast => MjtIntegrator::mjINT_IMPLICITFAST,
    } as i32;
    opt.cone = match p.cone {
        MujocoCone::Pyramidal => MjtCone::mjCONE_PYRAMIDAL,
        MujocoCone::Elliptic => MjtCone::mjCONE_ELLIPTIC,
    } as i32;
    opt.solver = match p.solver {
        MujocoSolver::Pgs => MjtSolver::mjSOL_PGS,
        MujocoSolver::Cg => MjtSolver::mjSOL_CG,
        MujocoSolver::Newton => MjtSolver::mjSOL_NEWTON,
    } as i32;
    opt.iterations = i32::try_from(p.iterations).unwrap_or(i32::MAX);
    opt.ls_iterations = i32::try_from(p.ls_iterations).unwrap_or(i32::MAX);
    opt.tolerance = p.tolerance;
    opt.impratio = p.impratio;
    opt.noslip_iterations = i32::try_from(p.noslip_iterations).unwrap_or(i32::MAX);
    let multiccd = MjtDisableBit::mjDSBL_MULTICCD as i32;
    if p.multiccd {
        opt.disableflags &= !multiccd;
    } else {
        opt.disableflags |= multiccd;
    }
    opt.disableflags |= MjtDisableBit::mjDSBL_AUTORESET as i32;
}

impl MjcfName for MujocoIntegrator {
    fn mjcf_name(&self) -> &'static str {
        match self {
            MujocoIntegrator::Euler => "Euler",
            MujocoIntegrator::Rk4 => "RK4",
            MujocoIntegrator::Implicit => "implicit",
            MujocoIntegrator::Implicitfast => "implicitfast",
        }
    }
}

impl MjcfName for MujocoCone {
    fn mjcf_name(&self) -> &'static str {
        match self {
            MujocoCone::Pyramidal => "pyramidal",
            MujocoCone::Elliptic => "elliptic",
        }
    }
}

impl MjcfName for MujocoSolver {
    fn mjcf_name(&self) -> &'static str {
        match self {
            MujocoSolver::Pgs => "PGS",
            MujocoSolver::Cg => "CG",
            MujocoSolver::Newton => "Newton",
        }
    }
}

/// The MJCF spelling of an option value.
trait MjcfName {
    fn mjcf_name(&self) -> &'static str;
}

/// A scene's compiled MuJoCo model, for running it outside SPOTS (e.g. with MuJoCo's own
/// `mujoco.rollout`, in `scripts/rollout_reference.py`).
#[derive(Clone, Debug)]
pub struct ModelExport {
    /// The compiled model in MuJoCo's binary format (MJB), options applied: load it with
    /// `mujoco.MjModel.from_binary_path`.
    pub mjb: Vec<u8>,
    /// The generated MJCF text, for scenes listed in `objects` (for reading).
    pub mjcf: Option<String>,
    /// Where the target's free joint is in `qpos`: position `[x, y, z]`, then `[w, x, y, z]`.
    pub target_qpos_address: usize,
    /// The model's initial `qpos` (loose bodies at their start poses).
    pub qpos0: Vec<f64>,
    /// The physics timestep, seconds.
    pub timestep: f64,
}

/// Compiles a scene's model and returns it as MJB bytes, with where the target is.
///
/// # Errors
/// As [`compile`], or when MuJoCo cannot serialise the model.
pub fn export_model(scene: &PreparedScene) -> Result<ModelExport, BackendError> {
    let c = compile(scene)?;
    let mut mjb = vec![0u8; c.model.size()];
    c.model
        .save_to_buffer(&mut mjb)
        .map_err(|e| err(format!("serialising the model: {e}")))?;
    let world = MujocoWorld::new(c)?;
    Ok(ModelExport {
        mjb,
        mjcf: world.mjcf().map(str::to_owned),
        target_qpos_address: world.target_qpos_address(),
        qpos0: world.model().qpos0().to_vec(),
        timestep: world.model().opt().timestep,
    })
}
