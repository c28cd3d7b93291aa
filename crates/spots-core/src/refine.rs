//! Coarse to fine: which candidates are simulated, between candidates and rollouts.
//!
//! The rule (`params.search`, docs/scene-format.md "Coarse to fine"):
//! 1. **Coarse pass.** In candidate order, a placed candidate joins the coarse set unless a
//!    member of the same orientation and yaw is nearer than `coarse` pitches. The pitch of
//!    an orientation and yaw is the median distance from a placed candidate to its nearest
//!    placed neighbour.
//! 2. **Fill.** When the coarse pass found nothing stable in the reasonable receptacle (or,
//!    without one, nothing stable at all), every placed candidate there is simulated, so a
//!    verdict of "nothing stable" is never the coarse pass's guess.
//! 3. **Refinement rounds.** The density is built and drawn from, exactly as for the
//!    result but without confirmations. Every coarse candidate that is drawn (as a sample
//!    or a mode) has its placed neighbours within `refine` pitches simulated. Rounds repeat
//!    until no draw is a coarse candidate with unsimulated neighbours, at most `rounds`.
//!
//! A candidate never simulated is `skipped`: it has no verdict and is never returned. In the
//! density, each simulated candidate stands for the skipped ones nearest it (its share of
//! the candidate grid, [`shares`]), so the density estimates the one every candidate would
//! give instead of piling up where the rounds refined.

use std::collections::HashMap;

use kiddo::{ImmutableKdTree, SquaredEuclidean};

use crate::candidates::Candidate;
use crate::rollout::Rollout;
use crate::stability::EndReason;

/// Candidates of one orientation and yaw are neighbours; others never are.
fn group_key(c: &Candidate) -> (usize, u64) {
    (c.orientation, c.yaw_deg.to_bits())
}

/// Per-candidate group ids (dense, in order of first appearance).
fn groups(cands: &[Candidate]) -> (Vec<usize>, usize) {
    let mut ids: HashMap<(usize, u64), usize> = HashMap::new();
    let g = cands
        .iter()
        .map(|c| {
            let n = ids.len();
            *ids.entry(group_key(c)).or_insert(n)
        })
        .collect();
    (g, ids.len())
}

fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum()
}

/// The placed candidates of a query grouped by orientation and yaw, with each group's pitch
/// and a k-d tree for neighbour queries.
pub struct Neighbourhoods {
    group: Vec<usize>,
    /// Per group: the pitch (m) and the tree over its placed candidates' points, with their
    /// candidate indices.
    members: Vec<Group>,
}

struct Group {
    pitch: f64,
    index: Vec<usize>,
    tree: Option<ImmutableKdTree<f64, 3>>,
}

impl std::fmt::Debug for Neighbourhoods {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Neighbourhoods")
            .field("groups", &self.members.len())
            .finish_non_exhaustive()
    }
}

impl Neighbourhoods {
    /// Groups the candidates whose `placed` flag is set.
    pub fn new(cands: &[Candidate], placed: &[bool]) -> Self {
        let (group, n) = groups(cands);
        let mut index: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (i, &g) in group.iter().enumerate() {
            if placed[i] {
                index[g].push(i);
            }
        }
        let members = index
            .into_iter()
            .map(|index| {
                let pts: Vec<[f64; 3]> = index.iter().map(|&i| cands[i].point).collect();
                let tree = (!pts.is_empty())
                    .then(|| ImmutableKdTree::new_from_slice(&pts).ok())
                    .flatten();
                let pitch = tree.as_ref().map_or(0.0, |t| median_spacing(t, &pts));
                Group { pitch, index, tree }
            })
            .collect();
        Self { group, members }
    }

    /// The pitch (m) of candidate `i`'s orientation and yaw.
    pub fn pitch(&self, i: usize) -> f64 {
        self.members[self.group[i]].pitch
    }

    /// The coarse set: in candidate order, each placed candidate unless one already chosen,
    /// of its orientation and yaw, lies nearer than `factor` pitches.
    pub fn coarse(&self, cands: &[Candidate], factor: f64) -> Vec<usize> {
        let mut out = Vec::new();
        for g in &self.members {
            // 1e-6 relative: a grid point exactly `factor` pitches away is not "nearer".
            let r = factor * g.pitch * (1.0 - 1e-6);
            if r <= 0.0 {
                out.extend(&g.index);
                continue;
            }
            // A hash grid of cell `r`: the chosen ones nearer than `r` lie in the 27 cells
            // around a point.
            let cell = |p: [f64; 3]| p.map(|x| (x / r).floor() as i64);
            let mut grid: HashMap<[i64; 3], Vec<[f64; 3]>> = HashMap::new();
            for &i in &g.index {
                let p = cands[i].point;
                let c = cell(p);
                let mut near = false;
                'scan: for dx in -1..=1 {
                    for dy in -1..=1 {
                        for dz in -1..=1 {
                            let k = [c[0] + dx, c[1] + dy, c[2] + dz];
                            if grid
                                .get(&k)
                                .is_some_and(|v| v.iter().any(|q| dist2(p, *q) < r * r))
                            {
                                near = true;
                                break 'scan;
                            }
                        }
                    }
                }
                if !near {
                    grid.entry(c).or_default().push(p);
                    out.push(i);
                }
            }
        }
        out.sort_unstable();
        out
    }

    /// The placed candidates of `i`'s orientation and yaw within `factor` pitches of it
    /// (`i` itself included, when placed), in index order.
    pub fn within(&self, cands: &[Candidate], i: usize, factor: f64) -> Vec<usize> {
        let g = &self.members[self.group[i]];
        let Some(tree) = &g.tree else {
            return Vec::new();
        };
        let r = factor * g.pitch * (1.0 + 1e-6);
        let mut out: Vec<usize> = tree
            .query(&cands[i].point)
            .within::<SquaredEuclidean<f64>>(r * r)
            .unsorted()
            .execute()
            .iter()
            .map(|n| g.index[n.item as usize])
            .collect();
        out.sort_unstable();
        out
    }
}

/// Median distance (m) from each point to its nearest other point; 0 for a lone point or
/// when every point has a twin at the same place.
fn median_spacing(tree: &ImmutableKdTree<f64, 3>, pts: &[[f64; 3]]) -> f64 {
    let two = std::num::NonZeroUsize::new(2).expect("2 is not zero");
    let mut d: Vec<f64> = pts
        .iter()
        .filter_map(|p| {
            tree.query(p)
                .nearest_n::<SquaredEuclidean<f64>>(two)
                .execute()
                .iter()
                .map(|n| n.distance)
                .filter(|d| *d > 1e-18)
                .reduce(f64::min)
                .map(f64::sqrt)
        })
        .collect();
    if d.is_empty() {
        return 0.0;
    }
    d.sort_unstable_by(f64::total_cmp);
    d[d.len() / 2]
}

/// Each candidate's share of the candidate grid in the density: 1 plus the number of
/// skipped candidates whose nearest simulated candidate of the same orientation and yaw it
/// is (ties to the lower index); 0 for skipped and unplaced ones. All ones (for the
/// simulated) when nothing was skipped, so an exhaustive run's density is unchanged.
pub fn shares(cands: &[Candidate], rollouts: &[Rollout]) -> Vec<f64> {
    let simulated = |i: usize| rollouts[i].start.is_some();
    let mut share: Vec<f64> = (0..cands.len())
        .map(|i| if simulated(i) { 1.0 } else { 0.0 })
        .collect();
    let skipped: Vec<usize> = (0..cands.len())
        .filter(|&i| rollouts[i].end == EndReason::Skipped)
        .collect();
    if skipped.is_empty() {
        return share;
    }
    let (group, n) = groups(cands);
    let mut index: Vec<Vec<usize>> = vec![Vec::new(); n];
    for i in (0..cands.len()).filter(|&i| simulated(i)) {
        index[group[i]].push(i);
    }
    let trees: Vec<Option<ImmutableKdTree<f64, 3>>> = index
        .iter()
        .map(|idx| {
            let pts: Vec<[f64; 3]> = idx.iter().map(|&i| cands[i].point).collect();
            ImmutableKdTree::new_from_slice(&pts).ok()
        })
        .collect();
    for s in skipped {
        let g = group[s];
        let Some(tree) = &trees[g] else { continue };
        let p = cands[s].point;
        let d = tree
            .query(&p)
            .nearest_one::<SquaredEuclidean<f64>>()
            .execute()
            .distance;
        let owner = tree
            .query(&p)
            .within::<SquaredEuclidean<f64>>(d + 1e-15)
            .unsorted()
            .execute()
            .iter()
            .map(|t| index[g][t.item as usize])
            .min();
        if let Some(o) = owner {
            share[o] += 1.0;
        }
    }
    share
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::DQuat;

    fn grid(n: usize, pitch: f64) -> Vec<Candidate> {
        let mut out = Vec::new();
        for i in 0..n {
            for j in 0..n {
                out.push(Candidate {
                    index: out.len(),
                    point: [i as f64 * pitch, j as f64 * pitch, 0.0],
                    orientation: 0,
                    yaw_deg: 0.0,
                    support: None,
                    rotation: DQuat::IDENTITY,
                });
            }
        }
        out
    }

    #[test]
    fn the_coarse_pass_of_a_square_grid_takes_every_other_row_and_column() {
        let c = grid(10, 0.012);
        let nb = Neighbourhoods::new(&c, &vec![true; c.len()]);
        assert!((nb.pitch(0) - 0.012).abs() < 1e-12);
        let coarse = nb.coarse(&c, 2.0);
        assert_eq!(coarse.len(), 25);
        assert!(
            coarse
                .iter()
                .all(|&i| (i / 10) % 2 == 0 && (i % 10) % 2 == 0)
        );
        // 2.5 (the default): every third; 1: every candidate.
        let third = nb.coarse(&c, 2.5);
        assert_eq!(third.len(), 16);
        assert!(
            third
                .iter()
                .all(|&i| (i / 10) % 3 == 0 && (i % 10) % 3 == 0)
        );
        assert_eq!(nb.coarse(&c, 1.0).len(), 100);
    }

    #[test]
    fn neighbourhoods_stay_within_an_orientation_and_radius() {
        let mut c = grid(5, 0.01);
        c[13].orientation = 1;
        let nb = Neighbourhoods::new(&c, &vec![true; c.len()]);
        // Centre 12 = (2, 2): its 4-neighbours and the 4 diagonals at 1.5 pitches, less 13.
        assert_eq!(nb.within(&c, 12, 1.5), vec![6, 7, 8, 11, 12, 16, 17, 18]);
        assert_eq!(nb.within(&c, 12, 1.0), vec![7, 11, 12, 17]);
        // Unplaced candidates are nobody's neighbours.
        let mut placed = vec![true; c.len()];
        placed[7] = false;
        let nb = Neighbourhoods::new(&c, &placed);
        assert_eq!(nb.within(&c, 12, 1.0), vec![11, 12, 17]);
    }

    #[test]
    fn shares_give_each_skipped_candidate_to_its_nearest_simulated_one() {
        let c = grid(4, 0.01);
        let placed = Rollout {
            start: Some(crate::math::PoseOut {
                position: [0.0; 3],
                quaternion: [1.0, 0.0, 0.0, 0.0],
            }),
            ..Rollout::not_placed(EndReason::AtRest)
        };
        let mut r: Vec<Rollout> = (0..c.len())
            .map(|_| Rollout::not_placed(EndReason::Skipped))
            .collect();
        r[0] = placed.clone();
        r[15] = placed;
        r[3] = Rollout::not_placed(EndReason::Blocked);
        let s = shares(&c, &r);
        // 14 placed-but-skipped: those nearer (0,0) go to 0, nearer (3,3) to 15; the
        // anti-diagonal ties go to 0.
        assert_eq!(s.iter().sum::<f64>(), 16.0 - 1.0);
        assert_eq!(s[3], 0.0);
        assert_eq!(s[1], 0.0);
        assert!(s[0] > s[15]);
        // Nothing skipped: all ones.
        let all: Vec<Rollout> = (0..c.len()).map(|_| r[0].clone()).collect();
        assert!(shares(&c, &all).iter().all(|x| *x == 1.0));
    }
}
