//! Helpers shared by the integration tests that compare whole results.

/// The result as JSON without what depends on the machine and the split: wall times and
/// the thread count.
pub fn comparable(r: &spots_core::VerifyResult) -> serde_json::Value {
    let mut v = serde_json::to_value(r).expect("serializes");
    let stats = v["stats"].as_object_mut().expect("stats");
    for k in [
        "wall_seconds",
        "rollout_seconds",
        "rollouts_per_second",
        "threads",
    ] {
        stats.remove(k).expect("timing field");
    }
    v
}
