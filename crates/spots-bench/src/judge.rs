//! The independent judge: is a returned pose truly stable?
//!
//! It shares nothing with the verifier that chose the pose except the scene's geometry and
//! the [`PhysicsBackend`] trait:
//!
//! * its own engine: MuJoCo, whichever backend verified (`--judge-backend` may name another
//!   one for development only, and the reports then say so on every table);
//! * a smaller timestep (1 ms against the verifier's 1/240 s) and a longer horizon with no
//!   early exit on success: 1.0 s of settling, then 1.5 s of perturbation, every sample
//!   checked;
//! * its own perturbations: 4 kicks at random times in the first half of the perturbation
//!   phase, 1.5 times the verifier's default strength (0.075 m/s and 0.45 rad/s, uniformly
//!   random directions), from seeds derived from the trial seed with a salt and the pose
//!   itself, which the verifier never uses;
//! * its own criterion, the one the benchmark issue specifies, written here and nowhere
//!   else: a pose is stable when the target never tilts more than 20 degrees from the
//!   returned orientation and never moves more than 0.05 m from the returned position, at
//!   any of the 250 samples of the 2.5 s rollout. A pose that starts interpenetrating the
//!   environment by more than 0.1 mm fails without being simulated. Whether the target is
//!   also at rest at the end (mean speed over the last 0.2 s below 0.02 m/s and 0.2 rad/s)
//!   is recorded beside the verdict and reported, but does not decide it: under these
//!   contacts a book standing alone on a bare floor, kicked, can still be rocking on its
//!   edges (about 0.3 rad/s, 2 degrees) when the rollout ends, so "at rest" measures the
//!   engine's dissipation, not the placement (`a_book_alone_on_a_floor_is_stable`);
//! * its own contact model: a contact time constant of 5 ms, fixed rather than tied to the
//!   timestep. Twice the timestep is the stiffest contact MuJoCo integrates; at the judge's
//!   1 ms a tapped book then rocks on its edges for over a second instead of settling (see
//!   `docs/benchmark.md`). 5 ms is stiffer than the verifier's MuJoCo contacts (16.7 ms, four
//!   timesteps at 1/240 s), so nothing sinks into its support.
//!
//! Verdicts are memoised per trial by the pose's exact bits, so a pose that two methods
//! both return is judged once, with the same kicks, and gets the same verdict.

use std::collections::HashMap;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;
use spots_core::BackendError;
use spots_core::geometry::to_ppose;
use spots_core::math::{DVec3, Pose, angle_between_deg};
use spots_core::physics::PhysicsBackend;
use spots_core::prepare::{PreparedScene, penetrates};

use super::scenarios::mix;

/// The judge's settings (fixed; documented in `docs/benchmark.md`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct JudgeSpec {
    /// Physics timestep, seconds.
    pub timestep: f64,
    /// Seconds between checks of the criterion.
    pub sample_interval: f64,
    /// Settling under gravity before the perturbations, seconds.
    pub settle: f64,
    /// Perturbation phase, seconds (kicks in its first half).
    pub perturb: f64,
    /// Number of kicks.
    pub kicks: usize,
    /// Linear velocity change per kick, m/s.
    pub linear: f64,
    /// Angular velocity change per kick, rad/s.
    pub angular: f64,
    /// Largest tilt from the returned orientation, degrees.
    pub max_tilt_deg: f64,
    /// Largest distance from the returned position, metres.
    pub max_drift: f64,
    /// The final window over which the target must be at rest, seconds.
    pub rest_window: f64,
    /// At rest: mean linear speed below this, m/s.
    pub rest_linear: f64,
    /// At rest: mean angular speed below this, rad/s.
    pub rest_angular: f64,
    /// Contact time constant for the MuJoCo judge, seconds (`params.mujoco.contact_time_constant`).
    pub contact_time_constant: f64,
}

impl Default for JudgeSpec {
    fn default() -> Self {
        Self {
            timestep: 0.001,
            sample_interval: 0.01,
            settle: 1.0,
            perturb: 1.5,
            kicks: 4,
            linear: 0.075,
            angular: 0.45,
            max_tilt_deg: 20.0,
            max_drift: 0.05,
            rest_window: 0.2,
            rest_linear: 0.02,
            rest_angular: 0.2,
            contact_time_constant: 0.005,
        }
    }
}

/// How a judged rollout ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum JudgeEnd {
    /// Stable: within the limits throughout, and at rest at the end.
    Stable,
    /// Tilted past the limit.
    Tilted,
    /// Moved past the limit.
    Drifted,
    /// Stable (within the limits throughout), but not yet at rest at the end.
    StillMoving,
    /// The pose starts inside the environment.
    Interpenetrating,
    /// The simulation produced non-finite values.
    Diverged,
}

/// The judge's verdict on one pose.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Verdict {
    /// Whether the pose is stable.
    pub stable: bool,
    /// How the rollout ended.
    pub end: JudgeEnd,
    /// Largest tilt, degrees.
    pub max_tilt_deg: f64,
    /// Largest drift, metres.
    pub max_drift: f64,
    /// Simulated seconds until the verdict.
    pub sim_seconds: f64,
    /// When the last kick came, simulated seconds from the start.
    pub last_kick_s: f64,
    /// Mean linear (m/s) and angular (rad/s) speed over the final rest window (zero when
    /// the rollout stopped early).
    pub end_speed: [f64; 2],
}

/// A judge bound to a backend and a trial's seed, with its memo.
pub struct Judge<'b> {
    backend: &'b dyn PhysicsBackend,
    spec: JudgeSpec,
    seed: u64,
    memo: HashMap<[u64; 7], Verdict>,
}

/// The salt that separates the judge's perturbation seeds from everything else.
const JUDGE_SALT: u64 = 0x4A55_D6E5_0B5E_55ED;

impl<'b> Judge<'b> {
    /// A judge for one trial.
    pub fn new(backend: &'b dyn PhysicsBackend, spec: JudgeSpec, trial_seed: u64) -> Self {
        Self {
            backend,
            spec,
            seed: mix(trial_seed ^ JUDGE_SALT),
            memo: HashMap::new(),
        }
    }

    /// Distinct poses judged so far.
    pub fn judged(&self) -> usize {
        self.memo.len()
    }

    /// Judges poses of the target in `scene` (verdicts in order). Poses judged before in
    /// this trial are not simulated again.
    ///
    /// # Errors
    /// A backend failure.
    pub fn judge(
        &mut self,
        scene: &PreparedScene,
        poses: &[Pose],
    ) -> Result<Vec<Verdict>, BackendError> {
        let mut todo: Vec<([u64; 7], Pose)> = Vec::new();
        for p in poses {
            let k = key(p);
            if !self.memo.contains_key(&k) && !todo.iter().any(|(t, _)| *t == k) {
                todo.push((k, *p));
            }
        }
        if !todo.is_empty() {
            let mut scene = scene.clone();
            scene.params.timestep = self.spec.timestep;
            scene.params.mujoco.contact_time_constant = Some(self.spec.contact_time_constant);
            let world = self.backend.build_world(&scene)?;
            let spec = &self.spec;
            let seed = self.seed;
            let verdicts: Vec<Result<Verdict, BackendError>> = todo
                .par_iter()
                .map_init(
                    || world.new_sim(),
                    |sim, (k, p)| {
                        if starts_inside(&scene, p) {
                            return Ok(Verdict {
                                stable: false,
                                end: JudgeEnd::Interpenetrating,
                                max_tilt_deg: 0.0,
                                max_drift: 0.0,
                                sim_seconds: 0.0,
                                last_kick_s: 0.0,
                                end_speed: [0.0, 0.0],
                            });
                        }
                        let sim = sim.as_mut().map_err(|e| e.clone())?;
                        let mut rng = ChaCha8Rng::seed_from_u64(mix(
                            seed ^ mix(k.iter().fold(0, |a, b| mix(a ^ b)))
                        ));
                        rollout(sim.as_mut(), p, spec, &mut rng)
                    },
                )
                .collect();
            for ((k, _), v) in todo.iter().zip(verdicts) {
                self.memo.insert(*k, v?);
            }
        }
        Ok(poses.iter().map(|p| self.memo[&key(p)]).collect())
    }
}

fn key(p: &Pose) -> [u64; 7] {
    let q = spots_core::math::quat_to_wxyz(p.rotation);
    [
        p.position.x.to_bits(),
        p.position.y.to_bits(),
        p.position.z.to_bits(),
        q[0].to_bits(),
        q[1].to_bits(),
        q[2].to_bits(),
        q[3].to_bits(),
    ]
}

/// Whether the target at `p` starts inside the environment (deeper than the tolerance).
pub(crate) fn starts_inside(scene: &PreparedScene, p: &Pose) -> bool {
    let pp = to_ppose(p);
    if penetrates(
        &pp,
        &scene.target_shape,
        &to_ppose(&Pose::IDENTITY),
        &scene.static_shape,
    ) {
        return true;
    }
    scene
        .loose_shapes
        .iter()
        .any(|(lp, ls)| penetrates(&pp, &scene.target_shape, lp, ls))
}

fn unit(rng: &mut ChaCha8Rng) -> DVec3 {
    // Rejection sampling in the unit ball: a uniform direction.
    loop {
        let v = DVec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let l = v.length();
        if l > 1e-3 && l <= 1.0 {
            return v / l;
        }
    }
}

/// One judged rollout: full horizon, checked every sample, stopping early only on failure.
fn rollout(
    sim: &mut dyn spots_core::physics::TargetSim,
    start: &Pose,
    spec: &JudgeSpec,
    rng: &mut ChaCha8Rng,
) -> Result<Verdict, BackendError> {
    let steps_per_sample = ((spec.sample_interval / spec.timestep).round() as usize).max(1);
    let dt = steps_per_sample as f64 * spec.timestep;
    let settle = (spec.settle / dt).ceil() as usize;
    let perturb = (spec.perturb / dt).ceil() as usize;
    let total = settle + perturb;
    let window = ((spec.rest_window / dt).ceil() as usize).max(1);
    let mut kicks: Vec<(usize, DVec3, DVec3)> = (0..spec.kicks)
        .map(|_| {
            let at = settle + rng.random_range(0..(perturb / 2).max(1));
            (at, unit(rng) * spec.linear, unit(rng) * spec.angular)
        })
        .collect();
    kicks.sort_by_key(|k| k.0);
    sim.reset(start);
    let mut max_tilt: f64 = 0.0;
    let mut max_drift: f64 = 0.0;
    let mut speeds = [0.0, 0.0];
    let last_kick_s = kicks.last().map_or(0.0, |k| k.0 as f64 * dt);
    let verdict = |end: JudgeEnd, i: usize, t: f64, d: f64, speed: [f64; 2]| Verdict {
        stable: matches!(end, JudgeEnd::Stable | JudgeEnd::StillMoving),
        end,
        max_tilt_deg: t,
        max_drift: d,
        sim_seconds: i as f64 * dt,
        last_kick_s,
        end_speed: speed,
    };
    for i in 0..total {
        for k in kicks.iter().filter(|k| k.0 == i) {
            sim.kick(k.1, k.2);
        }
        sim.step(steps_per_sample)?;
        let s = sim.target_state();
        if !s.pose.is_finite() || !s.linvel.is_finite() || !s.angvel.is_finite() {
            return Ok(verdict(
                JudgeEnd::Diverged,
                i + 1,
                max_tilt,
                max_drift,
                [0.0; 2],
            ));
        }
        max_tilt = max_tilt.max(angle_between_deg(start.rotation, s.pose.rotation));
        max_drift = max_drift.max((s.pose.position - start.position).length());
        if max_tilt > spec.max_tilt_deg {
            return Ok(verdict(
                JudgeEnd::Tilted,
                i + 1,
                max_tilt,
                max_drift,
                [0.0; 2],
            ));
        }
        if max_drift > spec.max_drift {
            return Ok(verdict(
                JudgeEnd::Drifted,
                i + 1,
                max_tilt,
                max_drift,
                [0.0; 2],
            ));
        }
        if i + window >= total {
            speeds[0] += s.linvel.length() / window as f64;
            speeds[1] += s.angvel.length() / window as f64;
        }
    }
    let end = if speeds[0] < spec.rest_linear && speeds[1] < spec.rest_angular {
        JudgeEnd::Stable
    } else {
        JudgeEnd::StillMoving
    };
    Ok(verdict(end, total, max_tilt, max_drift, speeds))
}

#[cfg(all(test, feature = "mujoco"))]
mod tests {
    use super::*;

    /// A 3 x 16 x 23 cm book (the bookshelf scenarios' target) on a floor, nothing else.
    fn floor_with_book() -> PreparedScene {
        let text = r#"{
            "version": 1,
            "objects": [{
                "name": "floor", "label": "floor",
                "geometry": {"type": "box", "size": [3.0, 3.0, 0.1]},
                "pose": {"position": [0.0, 0.0, -0.05]}
            }],
            "target": {
                "name": "book", "label": "book",
                "geometry": {"type": "box", "size": [0.03, 0.16, 0.23]},
                "mass": 0.4, "friction": 0.6,
                "orientations": [{"name": "standing"}]
            },
            "candidates": {"points": [[0.0, 0.0, 0.0]]}
        }"#;
        let scene = spots_core::load::parse_scene(text).expect("scene parses");
        let src = spots_core::load::SceneSource {
            scene,
            base_dir: ".".into(),
            file: None,
        };
        PreparedScene::new(&src).expect("scene prepares")
    }

    fn book_at(x: f64, tilt_deg: f64) -> Pose {
        let rot = spots_core::math::DQuat::from_rotation_y(tilt_deg.to_radians());
        // Resting on its narrow base, 0.1 mm above the floor (when upright).
        Pose::new(DVec3::new(x, 0.0, 0.1151), rot)
    }

    /// The sanity case behind the criterion: standing books on a bare floor, each kicked
    /// with its own seed, are all stable. 2 of these 16 are still rocking at the end (seen
    /// when this was written), which is why rest at the end is reported, not required.
    #[test]
    fn a_book_alone_on_a_floor_is_stable() {
        let backend = spots_physics::MujocoBackend;
        let scene = floor_with_book();
        let poses: Vec<Pose> = (0..16)
            .map(|i| book_at(-0.8 + 0.1 * i as f64, 0.0))
            .collect();
        let mut judge = Judge::new(&backend, JudgeSpec::default(), 7);
        let v = judge.judge(&scene, &poses).expect("judged");
        for (p, v) in poses.iter().zip(&v) {
            assert!(v.stable, "{p:?}: {v:?}");
            assert!(v.max_tilt_deg < 7.4, "{p:?}: {v:?}"); // the book's tipping angle
        }
    }

    /// A book leaned past its tipping angle (7.4 degrees) falls over: unstable, tilted.
    #[test]
    fn a_book_leaned_past_its_tipping_angle_falls() {
        let backend = spots_physics::MujocoBackend;
        let scene = floor_with_book();
        // Tilted 12 degrees about y and raised so that its lowest corner clears the floor.
        let mut p = book_at(0.0, 12.0);
        p.position.z += 0.02;
        let mut judge = Judge::new(&backend, JudgeSpec::default(), 7);
        let v = judge.judge(&scene, &[p]).expect("judged");
        assert!(!v[0].stable, "{v:?}");
        assert_eq!(v[0].end, JudgeEnd::Tilted, "{v:?}");
    }
}
