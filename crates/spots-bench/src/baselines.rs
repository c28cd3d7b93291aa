//! The methods measured on every trial: SPOTS and the four baselines.
//!
//! * **SPOTS**: the full pipeline (default `pose_drift` criterion, beta 0.1, samples from
//!   the density restricted to the reasoner's receptacle).
//! * **`spots_paper` criterion**: the same pipeline with the paper's eq. 1 and 2 in place of
//!   the default criterion (its own rollouts: the criterion decides when a rollout stops).
//! * **stability only**: reasoning off, beta = 1. With `exhaustive`, its candidates,
//!   placements and rollouts are exactly SPOTS's (same scene, seed and criterion), so it
//!   reuses them and only redoes the density with its own weights
//!   ([`spots_core::pipeline::resample`]). Coarse to fine refines where the reasoner's
//!   receptacle draws, so there it is a run of its own.
//! * **reasoning only**: no physics filter: candidates placed by the same shape cast, drawn
//!   uniformly among those the reasoner's receptacle claims (`r_r = 1`).
//! * **geometric sampler**: what pybullet-planning's `sample_placement` and robosuite's
//!   placement samplers do: uniform positions over the top of the chosen receptacle's
//!   bounding box (for a shelf tier, its floor), a uniformly random yaw, the target's lowest
//!   point 2 mm above that top, rejected while it overlaps anything; no physics.
//!
//! Time per query is what each method would cost on its own (see `docs/benchmark.md`).

use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;
use spots_core::candidates::{self, Placement};
use spots_core::geometry::to_ppose;
use spots_core::math::{DQuat, DVec3, Pose};
use spots_core::physics::PhysicsBackend;
use spots_core::pipeline::{VerifyOptions, VerifyResult, VerifyRun};
use spots_core::prepare::PreparedScene;
use spots_core::reasoning::{ObjectInfo, ReasoningRecord, SharedChooser, receptacles};
use spots_core::rewards::Reasonableness;
use spots_core::scene::Criterion;
use spots_core::{SceneSource, SpotsError};

use super::scenarios::mix;

/// A method of the benchmark.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// The full pipeline.
    Spots,
    /// The pipeline with the paper's criterion and reward.
    SpotsPaper,
    /// Physics only.
    StabilityOnly,
    /// Reasoning only.
    ReasoningOnly,
    /// Geometric sampler.
    Geometric,
}

impl Method {
    /// Every method, in table order.
    pub const ALL: [Method; 5] = [
        Method::Spots,
        Method::SpotsPaper,
        Method::StabilityOnly,
        Method::ReasoningOnly,
        Method::Geometric,
    ];

    /// The table's row label.
    pub fn label(self) -> &'static str {
        match self {
            Method::Spots => "SPOTS (ours)",
            Method::SpotsPaper => "SPOTS, `spots_paper` criterion",
            Method::StabilityOnly => "Stability only (beta = 1, no reasoning)",
            Method::ReasoningOnly => "Reasoning only (no physics)",
            Method::Geometric => "Geometric sampler (no physics)",
        }
    }

    /// Whether the method returns only poses its own physics verified.
    pub fn verifies(self) -> bool {
        matches!(
            self,
            Method::Spots | Method::SpotsPaper | Method::StabilityOnly
        )
    }
}

/// One pose a method returned.
#[derive(Clone, Debug, PartialEq)]
pub struct Proposal {
    /// The pose.
    pub pose: Pose,
    /// The method's own verdict, for methods that verify (`None` otherwise).
    pub verified: Option<bool>,
}

/// What one method did on one trial.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The method.
    pub method: Method,
    /// Wall seconds the method would take on its own.
    pub seconds: f64,
    /// Candidate poses it evaluated (simulated, or sampled and checked for overlap).
    pub tested: usize,
    /// LLM prompt and completion tokens spent (when a reasoner ran).
    pub tokens: Option<[u64; 2]>,
    /// The poses it returned, best first.
    pub proposals: Vec<Proposal>,
}

/// The reasoner's decision on a trial, shared by the methods that use it.
#[derive(Clone, Debug)]
pub struct Decision {
    /// What it decided.
    pub record: ReasoningRecord,
    /// The chosen receptacle's `r_r` region.
    pub region: Reasonableness,
    /// Wall seconds of the reasoning step (receptacles, contents, ranking).
    pub seconds: f64,
}

/// Runs the reasoner once for a trial (every method that reasons uses this decision).
///
/// # Errors
/// A reasoner failure, or a choice that is not a receptacle of the scene.
pub fn reason(
    src: &SceneSource,
    scene: &PreparedScene,
    chooser: &SharedChooser,
) -> Result<Decision, SpotsError> {
    let t = Instant::now();
    let recs = receptacles(&src.scene, scene);
    let infos: Vec<_> = recs.iter().map(|(i, _)| i.clone()).collect();
    let target = ObjectInfo {
        label: scene.target.label.clone(),
        attributes: scene.target.attributes.clone(),
    };
    let record = chooser
        .choose(&target, &infos, &src.scene.instruction)
        .map_err(SpotsError::Reasoner)?;
    let region = recs
        .into_iter()
        .find(|(i, _)| i.name == record.chosen)
        .map(|(_, r)| r)
        .ok_or_else(|| {
            SpotsError::Reasoner(format!(
                "reasoner chose {:?}, which is not a receptacle of the scene",
                record.chosen
            ))
        })?;
    Ok(Decision {
        record,
        region,
        seconds: t.elapsed().as_secs_f64(),
    })
}

fn proposals(r: &VerifyResult) -> Vec<Proposal> {
    r.candidates
        .iter()
        .map(|c| Proposal {
            pose: Pose::new(
                DVec3::from_array(c.position),
                DQuat::from_xyzw(
                    c.quaternion[1],
                    c.quaternion[2],
                    c.quaternion[3],
                    c.quaternion[0],
                ),
            ),
            verified: Some(r.tested.get(c.index).is_some_and(|t| t.stable)),
        })
        .collect()
}

fn tokens(d: Option<&Decision>, llm: bool) -> Option<[u64; 2]> {
    if llm {
        d.map(|d| d.record.tokens)
    } else {
        None
    }
}

/// The pipeline runs: SPOTS and, on the same rollouts, stability only.
pub struct PipelineRuns {
    /// SPOTS's run (kept for the stability-only resampling and the trial record).
    pub run: VerifyRun,
    /// SPOTS.
    pub spots: Outcome,
    /// Stability only.
    pub stability_only: Outcome,
}

/// Runs SPOTS, and stability only; `exhaustive` simulates every candidate instead of coarse
/// to fine, and then stability only reuses SPOTS's rollouts.
///
/// # Errors
/// Scene, backend or density errors.
pub fn spots_and_stability_only(
    src: &SceneSource,
    backend: &dyn PhysicsBackend,
    samples: usize,
    decision: Option<&Decision>,
    llm: bool,
    exhaustive: bool,
) -> Result<PipelineRuns, SpotsError> {
    let opts = VerifyOptions {
        samples: Some(samples),
        reasonable: decision.map(|d| d.region.clone()),
        exhaustive: Some(exhaustive),
        ..VerifyOptions::default()
    };
    let t = Instant::now();
    let run = spots_core::verify(src, backend, &opts, &|_| {})?;
    let verify_seconds = t.elapsed().as_secs_f64();
    let spots = Outcome {
        method: Method::Spots,
        seconds: verify_seconds + decision.map_or(0.0, |d| d.seconds),
        tested: run.result.stats.simulated,
        tokens: tokens(decision, llm),
        proposals: proposals(&run.result),
    };
    let stability_only = if exhaustive {
        // The same candidates, placements and rollouts (nothing about them depends on r_r
        // or beta), new weights. On its own it would cost the same verify run without the
        // reasoner: candidates, rollouts and one density stage over the same stable points.
        let stab = spots_core::pipeline::resample(&run, backend, 1.0, None)?;
        Outcome {
            method: Method::StabilityOnly,
            seconds: verify_seconds,
            tested: stab.stats.simulated,
            tokens: None,
            proposals: proposals(&stab),
        }
    } else {
        // Coarse to fine chose SPOTS's rollouts by where its receptacle draws: its own run.
        let opts = VerifyOptions {
            samples: Some(samples),
            beta: Some(1.0),
            exhaustive: Some(false),
            ..VerifyOptions::default()
        };
        let t = Instant::now();
        let stab = spots_core::verify(src, backend, &opts, &|_| {})?;
        Outcome {
            method: Method::StabilityOnly,
            seconds: t.elapsed().as_secs_f64(),
            tested: stab.result.stats.simulated,
            tokens: None,
            proposals: proposals(&stab.result),
        }
    };
    Ok(PipelineRuns {
        run,
        spots,
        stability_only,
    })
}

/// SPOTS with the paper's criterion and reward (eq. 1 and 2, sigma 0.02); `exhaustive` as
/// for [`spots_and_stability_only`].
///
/// # Errors
/// Scene, backend or density errors.
pub fn spots_paper(
    src: &SceneSource,
    backend: &dyn PhysicsBackend,
    samples: usize,
    decision: Option<&Decision>,
    llm: bool,
    exhaustive: bool,
) -> Result<Outcome, SpotsError> {
    let opts = VerifyOptions {
        samples: Some(samples),
        criterion: Some(Criterion::SpotsPaper { sigma: 0.02 }),
        reasonable: decision.map(|d| d.region.clone()),
        exhaustive: Some(exhaustive),
        ..VerifyOptions::default()
    };
    let t = Instant::now();
    let run = spots_core::verify(src, backend, &opts, &|_| {})?;
    Ok(Outcome {
        method: Method::SpotsPaper,
        seconds: t.elapsed().as_secs_f64() + decision.map_or(0.0, |d| d.seconds),
        tested: run.result.stats.simulated,
        tokens: tokens(decision, llm),
        proposals: proposals(&run.result),
    })
}

/// Reasoning only: candidates generated and placed exactly as the pipeline does, then
/// `samples` of them drawn uniformly among those with `r_r = 1` (among all placed ones when
/// the receptacle claims none, or without a reasoner). No physics.
///
/// # Errors
/// An empty candidate set.
pub fn reasoning_only(
    src: &SceneSource,
    scene: &PreparedScene,
    prep_seconds: f64,
    samples: usize,
    decision: Option<&Decision>,
    llm: bool,
    seed: u64,
) -> Result<Outcome, SpotsError> {
    let t = Instant::now();
    let cands = candidates::generate(scene, &src.scene.candidates)?;
    let placed: Vec<(usize, Pose)> = cands
        .par_iter()
        .enumerate()
        .filter_map(|(i, c)| match candidates::place(scene, c) {
            Placement::Placed(p) => Some((i, p)),
            _ => None,
        })
        .collect();
    let radius = scene.params.receptacle_radius;
    let inside: Vec<Pose> = placed
        .iter()
        .filter(|(i, _)| decision.is_some_and(|d| d.region.reward(cands[*i].point, radius) > 0.0))
        .map(|(_, p)| *p)
        .collect();
    let pool: Vec<Pose> = if inside.is_empty() {
        placed.iter().map(|(_, p)| *p).collect()
    } else {
        inside
    };
    let mut rng = ChaCha8Rng::seed_from_u64(mix(seed ^ 0x5EA5_0000_0000_0001));
    let mut idx: Vec<usize> = (0..pool.len()).collect();
    let want = samples.min(pool.len());
    for k in 0..want {
        let j = rng.random_range(k..idx.len());
        idx.swap(k, j);
    }
    let proposals = idx[..want]
        .iter()
        .map(|&k| Proposal {
            pose: pool[k],
            verified: None,
        })
        .collect();
    Ok(Outcome {
        method: Method::ReasoningOnly,
        seconds: prep_seconds + decision.map_or(0.0, |d| d.seconds) + t.elapsed().as_secs_f64(),
        tested: cands.len(),
        tokens: tokens(decision, llm),
        proposals,
    })
}

/// The support rectangle a geometric sampler draws from: a frame whose xy-plane is the
/// support surface, with half extents.
struct Support {
    frame: Pose,
    half: [f64; 2],
}

fn support_of(region: &Reasonableness) -> Support {
    match region {
        Reasonableness::Object { shape, .. } => {
            // The top of the object's world bounding box.
            let aabb = shape.1.compute_aabb(&shape.0);
            let (lo, hi) = (aabb.mins, aabb.maxs);
            Support {
                frame: Pose::from_position(DVec3::new(
                    f64::from(lo.x + hi.x) / 2.0,
                    f64::from(lo.y + hi.y) / 2.0,
                    f64::from(hi.z),
                )),
                half: [f64::from(hi.x - lo.x) / 2.0, f64::from(hi.y - lo.y) / 2.0],
            }
        }
        Reasonableness::Region {
            pose, half_extents, ..
        } => {
            // A region's box is the free space above its support surface: sample on its floor.
            let t = pose.translation;
            let q = pose.rotation;
            let rot = DQuat::from_xyzw(
                f64::from(q.x),
                f64::from(q.y),
                f64::from(q.z),
                f64::from(q.w),
            );
            let c = DVec3::new(f64::from(t.x), f64::from(t.y), f64::from(t.z));
            Support {
                frame: Pose::new(c + rot * DVec3::new(0.0, 0.0, -half_extents[2]), rot),
                half: [half_extents[0], half_extents[1]],
            }
        }
    }
}

/// The geometric sampler: uniform over the top of the receptacle's bounding box (a tier's
/// floor), uniform yaw, no physics; poses that overlap anything are redrawn (at most 100
/// draws per requested sample). The receptacle is the reasoner's choice (a receptacle drawn
/// at random without a reasoner).
///
/// # Errors
/// None in practice; the signature matches the other methods.
pub fn geometric(
    src: &SceneSource,
    scene: &PreparedScene,
    prep_seconds: f64,
    samples: usize,
    decision: Option<&Decision>,
    llm: bool,
    seed: u64,
) -> Result<Outcome, SpotsError> {
    let t = Instant::now();
    let mut rng = ChaCha8Rng::seed_from_u64(mix(seed ^ 0x6E0_0000_0000_0002));
    let region = match decision {
        Some(d) => Some(d.region.clone()),
        None => {
            let recs = receptacles(&src.scene, scene);
            if recs.is_empty() {
                None
            } else {
                let k = rng.random_range(0..recs.len());
                recs.into_iter().nth(k).map(|(_, r)| r)
            }
        }
    };
    let mut proposals = Vec::new();
    let mut tested = 0;
    if let Some(region) = region {
        let sup = support_of(&region);
        let eps = 0.002;
        while proposals.len() < samples && tested < 100 * samples {
            tested += 1;
            let (_, q) = &scene.orientations[rng.random_range(0..scene.orientations.len())];
            let yaw = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
            let rot = (DQuat::from_rotation_z(yaw) * *q).normalize();
            // The target's extent in the support frame, to keep its footprint on the support.
            let local_rot = sup.frame.rotation.inverse() * rot;
            let aabb = scene
                .target_shape
                .compute_aabb(&to_ppose(&Pose::new(DVec3::ZERO, local_rot)));
            let (lo, hi) = (aabb.mins, aabb.maxs);
            let mut xy = [0.0; 2];
            for (a, x) in xy.iter_mut().enumerate() {
                let (l, h) = if a == 0 { (lo.x, hi.x) } else { (lo.y, hi.y) };
                let min = -sup.half[a] - f64::from(l);
                let max = sup.half[a] - f64::from(h);
                *x = if min < max {
                    rng.random_range(min..max)
                } else {
                    0.0
                };
            }
            let local = DVec3::new(xy[0], xy[1], eps - f64::from(lo.z));
            let pose = Pose::new(sup.frame.transform_point(local), rot);
            if !super::judge::starts_inside(scene, &pose) {
                proposals.push(Proposal {
                    pose,
                    verified: None,
                });
            }
        }
    }
    Ok(Outcome {
        method: Method::Geometric,
        seconds: prep_seconds + decision.map_or(0.0, |d| d.seconds) + t.elapsed().as_secs_f64(),
        tested,
        tokens: tokens(decision, llm),
        proposals,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenarios::{self, Scenario};

    #[test]
    fn stability_only_on_spots_rollouts_equals_a_fresh_stability_only_run() {
        let dir = tempfile::tempdir().expect("tempdir");
        scenarios::write_meshes(dir.path()).expect("mesh");
        let trial =
            scenarios::generate(Scenario::BookshelfTwoTier, 0, 3, dir.path()).expect("trial");
        let src = &trial.source;
        let prepared = PreparedScene::new(src).expect("prepared");
        let region = receptacles(&src.scene, &prepared)
            .into_iter()
            .find(|(i, _)| i.name == trial.truth.receptacle)
            .map(|(_, r)| r)
            .expect("truth is a receptacle");
        let backend = spots_physics::RapierBackend::default();
        let opts = VerifyOptions {
            samples: Some(10),
            reasonable: Some(region.clone()),
            exhaustive: Some(true),
            ..VerifyOptions::default()
        };
        let run = spots_core::verify(src, &backend, &opts, &|_| {}).expect("spots");
        // The same weights give the same samples...
        let same =
            spots_core::pipeline::resample(&run, &backend, run.result.params.beta, Some(&region))
                .expect("resample");
        assert_eq!(same.candidates, run.result.candidates);
        // ...and beta = 1 without reasoning gives what a fresh stability-only run returns.
        let stab = spots_core::pipeline::resample(&run, &backend, 1.0, None).expect("resample");
        let fresh = spots_core::verify(
            src,
            &backend,
            &VerifyOptions {
                samples: Some(10),
                beta: Some(1.0),
                exhaustive: Some(true),
                ..VerifyOptions::default()
            },
            &|_| {},
        )
        .expect("stability only");
        assert!(!stab.candidates.is_empty());
        assert_eq!(stab.candidates, fresh.result.candidates);
        assert_eq!(stab.tested, fresh.result.tested);
    }
}
