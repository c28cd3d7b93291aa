//! Receptacles and the reasoning hook: which receptacle is the reasonable one.
//!
//! The scene declares receptacles (objects with `receptacle: true`, and named `regions`
//! of objects such as shelf tiers). Their contents are found geometrically. A
//! [`ReceptacleChooser`] (the `spots-reason` crate provides the embedded and LLM ones)
//! ranks them; the best one's [`Reasonableness`] gives `r_r` in the density weight.

use std::collections::BTreeMap;
use std::sync::Arc;

use parry3d::math::Pose as PPose;
use parry3d::shape::SharedShape;
use serde::Serialize;

use crate::geometry::{parry_compound, pose_from_spec, to_ppose};
use crate::math::{DVec3, Pose};
use crate::prepare::PreparedScene;
use crate::rewards::Reasonableness;
use crate::scene::Scene;

/// An object as the reasoner sees it: a label and attributes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ObjectInfo {
    /// Free-text label.
    pub label: String,
    /// Attributes.
    pub attributes: BTreeMap<String, String>,
}

/// A receptacle as the reasoner sees it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReceptacleInfo {
    /// Unique name.
    pub name: String,
    /// Free-text label.
    pub label: String,
    /// Attributes.
    pub attributes: BTreeMap<String, String>,
    /// The objects resting in or on it, receptacles excepted (they are choices, not
    /// examples).
    pub contents: Vec<ObjectInfo>,
}

/// One ranked receptacle.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RankedInfo {
    /// Receptacle name.
    pub name: String,
    /// Score (higher is better).
    pub score: f64,
    /// Short rationale.
    pub rationale: String,
}

/// What the reasoner decided, as recorded in results and recordings (never an API key).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReasoningRecord {
    /// Which reasoner answered (e.g. "embedded", "llm").
    pub reasoner: String,
    /// The instruction it was given.
    pub instruction: String,
    /// The chosen (best-ranked) receptacle.
    pub chosen: String,
    /// Why.
    pub rationale: String,
    /// Every receptacle, best first.
    pub ranking: Vec<RankedInfo>,
    /// The prompt sent, if any (LLM).
    pub prompt: Option<String>,
    /// The raw reply, if any (LLM).
    pub reply: Option<String>,
    /// Prompt and completion tokens.
    pub tokens: [u64; 2],
    /// Warnings (e.g. a fallback to the embedded reasoner).
    pub warnings: Vec<String>,
}

/// Ranks receptacles for a target. Implemented by `spots-reason`'s reasoners.
pub trait ReceptacleChooser: Send + Sync {
    /// Ranks the receptacles and records why.
    ///
    /// # Errors
    /// A message saying why no ranking could be made (exit code 1).
    fn choose(
        &self,
        target: &ObjectInfo,
        receptacles: &[ReceptacleInfo],
        instruction: &str,
    ) -> Result<ReasoningRecord, String>;
}

/// A shared chooser.
pub type SharedChooser = Arc<dyn ReceptacleChooser>;

/// The scene's receptacles with their contents and their `r_r` regions, in scene order.
pub fn receptacles(
    scene: &Scene,
    prepared: &PreparedScene,
) -> Vec<(ReceptacleInfo, Reasonableness)> {
    // Every labelled environment body's world AABB, to find contents (an object without a
    // label says nothing about what belongs where). A receptacle is never another's
    // content: a dish rack on a table is where plates may go instead, not an example of
    // what the table holds.
    let is_receptacle = |name: &str| {
        scene
            .objects
            .iter()
            .any(|o| o.name == name && (o.receptacle || !o.regions.is_empty()))
    };
    let bodies: Vec<(&str, ObjectInfo, parry3d::bounding_volume::Aabb)> = prepared
        .fixed
        .iter()
        .chain(&prepared.loose)
        .filter(|b| !b.label.trim().is_empty() && !is_receptacle(&b.name))
        .map(|b| {
            let shape = parry_compound(&b.parts);
            (
                b.name.as_str(),
                ObjectInfo {
                    label: b.label.clone(),
                    attributes: b.attributes.clone(),
                },
                shape.compute_aabb(&to_ppose(&b.pose)),
            )
        })
        .collect();
    let mut out = Vec::new();
    for o in &scene.objects {
        let Some(body) = prepared
            .fixed
            .iter()
            .chain(&prepared.loose)
            .find(|b| b.name == o.name)
        else {
            continue;
        };
        if o.receptacle {
            let shape: (PPose, SharedShape) = (to_ppose(&body.pose), parry_compound(&body.parts));
            let aabb = shape.1.compute_aabb(&shape.0);
            let contents = bodies
                .iter()
                .filter(|(n, _, a)| {
                    let c = a.center();
                    *n != o.name
                        && c.x >= aabb.mins.x
                        && c.x <= aabb.maxs.x
                        && c.y >= aabb.mins.y
                        && c.y <= aabb.maxs.y
                        && a.mins.z >= aabb.mins.z
                        && a.mins.z <= aabb.maxs.z + 0.02
                })
                .map(|(_, info, _)| info.clone())
                .collect();
            out.push((
                ReceptacleInfo {
                    name: o.name.clone(),
                    label: o.label.clone(),
                    attributes: o.attributes.clone(),
                    contents,
                },
                Reasonableness::Object {
                    name: o.name.clone(),
                    shape,
                },
            ));
        }
        for r in &o.regions {
            let pose: Pose = body.pose.mul(&pose_from_spec(&r.pose));
            let half = DVec3::from_array(r.size) * 0.5;
            let inv = pose.inverse();
            let contents = bodies
                .iter()
                .filter(|(n, _, a)| {
                    let c = a.center();
                    let l = inv.transform_point(DVec3::new(
                        f64::from(c.x),
                        f64::from(c.y),
                        f64::from(c.z),
                    ));
                    *n != o.name && l.abs().cmple(half).all()
                })
                .map(|(_, info, _)| info.clone())
                .collect();
            out.push((
                ReceptacleInfo {
                    name: r.name.clone(),
                    label: r.label.clone(),
                    attributes: r.attributes.clone(),
                    contents,
                },
                Reasonableness::Region {
                    name: r.name.clone(),
                    pose: to_ppose(&pose),
                    half_extents: half.to_array(),
                },
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_receptacle_on_another_is_a_choice_not_its_content() {
        let scene = crate::load::parse_scene(
            r#"{"version": 1, "objects": [
              {"name": "table", "label": "table", "fixed": true, "receptacle": true,
               "pose": {"position": [0, 0, 0.35]},
               "geometry": {"type": "box", "size": [1.0, 0.8, 0.7]}},
              {"name": "rack", "label": "dish rack", "fixed": true, "receptacle": true,
               "pose": {"position": [-0.2, 0, 0.75]},
               "geometry": {"type": "box", "size": [0.3, 0.3, 0.1]}},
              {"name": "shelf", "label": "shelf", "fixed": true,
               "pose": {"position": [0.3, 0, 0.8]},
               "geometry": {"type": "box", "size": [0.2, 0.2, 0.2]},
               "regions": [{"name": "tier", "label": "tier", "size": [0.2, 0.2, 0.1],
                            "pose": {"position": [0, 0, 0.15]}}]},
              {"name": "cup", "label": "cup", "fixed": true,
               "pose": {"position": [0.1, 0.3, 0.75]},
               "geometry": {"type": "box", "size": [0.05, 0.05, 0.1]}}],
             "target": {"geometry": {"type": "box", "size": [0.05, 0.05, 0.05]},
                        "orientations": [{}]},
             "candidates": {"points": [[0, 0.3, 0.8]]}}"#,
        )
        .expect("scene parses");
        let src = crate::load::from_scene(scene, ".").expect("scene is valid");
        let prepared = PreparedScene::new(&src).expect("prepared");
        let recs = receptacles(&src.scene, &prepared);
        let contents = |name: &str| -> Vec<String> {
            recs.iter()
                .find(|(i, _)| i.name == name)
                .map(|(i, _)| i.contents.iter().map(|o| o.label.clone()).collect())
                .expect("receptacle")
        };
        // The cup is the table's only example: the rack and the shelf are destinations.
        assert_eq!(contents("table"), vec!["cup".to_owned()]);
        assert!(contents("rack").is_empty());
        assert!(contents("tier").is_empty());
    }
}
