//! Polishing match ends to the vertex their neighbouring matches agree with.
//!
//! After matching, each end sits on a vertex chosen from descriptors and diffusion
//! distances: right to within a few edges, but rarely the vertex nearest the true point
//! (features are detected on each scan alone, and a virtual scan's vertex is mapped to
//! the nearest vertex of the complete shape). Neighbouring matches pin an end down more
//! finely: near a point the surface bends little between frames of a body, so the
//! straight-line distances from an end to the ends of its `neighbours` nearest matches
//! are the same on both scans, up to a change of length unit. Each end in turn moves, on
//! its own mesh, to the vertex within `radius` mean edge lengths whose distances to those
//! matches' ends agree best (sum of squared differences, the `trim` largest left out so
//! one wrong neighbour does not pull). The unit ratio is the median ratio of the
//! neighbours' distances on the two scans, so a uniform scale change of either scan
//! changes nothing.
//!
//! Straight-line rather than diffusion distances: they are the same on a complete shape
//! and a partial scan of it (heat on the complete shape also flows through the parts the
//! scan never saw), and at a few per cent of the body's size they change little under
//! articulated motion.
//!
//! ```
//! use hkt_track::hkt::polish::{polish, PolishParams};
//! use hkt_track::hkt::Match;
//! use hkt_track::mesh::shapes::grid;
//! let a = grid(12, 12);
//! // The identity matching with one end one vertex off: polishing puts it back.
//! let mut m: Vec<Match> = (0..a.vertex_count())
//!     .step_by(7)
//!     .map(|v| Match { a: v, b: v, score: 1.0 })
//!     .collect();
//! let k = 5;
//! m[k].b += 1;
//! let moved = polish(&a, &a, &mut m, &PolishParams::default());
//! assert!(moved >= 1);
//! assert_eq!(m[k].a, m[k].b);
//! ```

use std::collections::{BTreeSet, VecDeque};

use super::Match;
use crate::mesh::{dist, topology, Mesh};

/// Parameters of [`polish`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PolishParams {
    /// Search radius around an end, in mean edge lengths of its mesh; 0 turns polishing off.
    pub radius: f64,
    /// Nearest other matches an end is measured against.
    pub neighbours: usize,
    /// Largest squared differences left out of each end's sum.
    pub trim: usize,
    /// Rounds (each moves the B ends, then the A ends; stops when nothing moves).
    pub rounds: usize,
    /// An end whose root-mean-square disagreement is at most this (mean edge lengths)
    /// stays.
    pub min_rms: f64,
    /// A move must lower the end's sum by at least this share.
    pub min_gain: f64,
}

impl Default for PolishParams {
    fn default() -> Self {
        Self {
            radius: 1.0,
            neighbours: 6,
            trim: 2,
            rounds: 2,
            min_rms: 0.5,
            min_gain: 0.3,
        }
    }
}

/// Polish both ends of `matches` (`a -> b`, vertices of the meshes `a`, `b`) in place
/// (module docs). No two matches share an end afterwards if none did before. Returns the
/// number of moves.
pub fn polish(a: &Mesh, b: &Mesh, matches: &mut [Match], p: &PolishParams) -> usize {
    if p.radius <= 0.0 || p.neighbours == 0 || matches.len() <= p.neighbours {
        return 0;
    }
    let (adj_a, adj_b) = (topology::vertex_neighbors(a), topology::vertex_neighbors(b));
    let mut moves = 0;
    for _ in 0..p.rounds {
        let before = moves;
        let mut ends: Vec<(usize, usize)> = matches.iter().map(|m| (m.b, m.a)).collect();
        moves += polish_side(b, &adj_b, a, &mut ends, p);
        let mut flipped: Vec<(usize, usize)> = ends.iter().map(|&(mv, fx)| (fx, mv)).collect();
        moves += polish_side(a, &adj_a, b, &mut flipped, p);
        for (m, &(va, vb)) in matches.iter_mut().zip(&flipped) {
            m.a = va;
            m.b = vb;
        }
        if moves == before {
            break;
        }
    }
    moves
}

/// Polish only the first end of each pair `(moving, fixed)`: `moving` on the mesh
/// `mesh` (`adj`: its [`topology::vertex_neighbors`]); the fixed ends on `other` stay
/// where they are (for points whose other end is an identity, such as a track's point on
/// the reference). Returns the number of moves.
pub fn polish_one_side(
    mesh: &Mesh,
    adj: &topology::Adjacency,
    other: &Mesh,
    ends: &mut [(usize, usize)],
    p: &PolishParams,
) -> usize {
    if p.radius <= 0.0 || p.neighbours == 0 || ends.len() <= p.neighbours {
        return 0;
    }
    let mut moves = 0;
    for _ in 0..p.rounds {
        let m = polish_side(mesh, adj, other, ends, p);
        moves += m;
        if m == 0 {
            break;
        }
    }
    moves
}

/// Move the first end of each pair `(moving, fixed)` on `mesh` (module docs).
fn polish_side(
    mesh: &Mesh,
    adj: &topology::Adjacency,
    other: &Mesh,
    ends: &mut [(usize, usize)],
    p: &PolishParams,
) -> usize {
    let n = ends.len();
    let pos = &mesh.positions;
    let fixed = |i: usize| other.positions[ends[i].1];
    // Each match's nearest others and their distances, by the fixed ends (they do not
    // move in this pass).
    let near: Vec<Vec<(usize, f64)>> = (0..n)
        .map(|i| {
            let mut d: Vec<(usize, f64)> = (0..n)
                .filter(|&j| j != i)
                .map(|j| (j, dist(fixed(i), fixed(j))))
                .collect();
            d.sort_by(|x, y| x.1.total_cmp(&y.1).then(x.0.cmp(&y.0)));
            d.truncate(p.neighbours);
            d
        })
        .collect();
    // Length unit of the moving mesh per unit of the other one.
    let mut ratios: Vec<f64> = near
        .iter()
        .enumerate()
        .flat_map(|(i, js)| js.iter().map(move |&(j, df)| (i, j, df)))
        .filter(|&(_, _, df)| df > 0.0)
        .map(|(i, j, df)| dist(pos[ends[i].0], pos[ends[j].0]) / df)
        .collect();
    if ratios.is_empty() {
        return 0;
    }
    ratios.sort_by(f64::total_cmp);
    let unit = ratios[ratios.len() / 2];
    let edge = mesh.mean_edge_length();
    let radius = p.radius * edge;
    // Terms kept of each sum (`n > neighbours`, so every end has `neighbours` of them).
    let keep = p.neighbours.saturating_sub(p.trim).max(1);
    let mut sq: Vec<f64> = Vec::with_capacity(p.neighbours);
    let mut cost = |i: usize, x: [f64; 3]| -> f64 {
        sq.clear();
        sq.extend(near[i].iter().map(|&(j, df)| {
            let e = dist(x, pos[ends[j].0]) - unit * df;
            e * e
        }));
        sq.sort_by(f64::total_cmp);
        sq[..keep].iter().sum()
    };
    // All ends choose from the same state (the order of the matches does not matter);
    // a vertex already some match's end is not taken.
    let mut taken: BTreeSet<usize> = ends.iter().map(|e| e.0).collect();
    let mut chosen: Vec<usize> = Vec::with_capacity(n);
    for (i, &(start, _)) in ends.iter().enumerate() {
        let here = cost(i, pos[start]);
        // An end its neighbours already agree with stays (their own errors are noise).
        if (here / keep as f64).sqrt() <= p.min_rms * edge {
            chosen.push(start);
            continue;
        }
        let mut best = (here, start);
        for v in ball(adj, pos, start, radius) {
            let c = cost(i, pos[v]);
            if c < best.0 {
                best = (c, v);
            }
        }
        chosen.push(if best.0 <= (1.0 - p.min_gain) * here {
            best.1
        } else {
            start
        });
    }
    let mut moves = 0;
    for (e, &v) in ends.iter_mut().zip(&chosen) {
        if v != e.0 && !taken.contains(&v) {
            taken.remove(&e.0);
            taken.insert(v);
            e.0 = v;
            moves += 1;
        }
    }
    moves
}

/// Vertices reachable from `start` over edges without leaving the ball of `radius`
/// around it (so a search does not jump a gap to another limb), `start` excluded.
pub(crate) fn ball(
    adj: &topology::Adjacency,
    pos: &[[f64; 3]],
    start: usize,
    radius: f64,
) -> Vec<usize> {
    let mut out = Vec::new();
    let mut seen = BTreeSet::from([start]);
    let mut queue = VecDeque::from([start]);
    while let Some(v) = queue.pop_front() {
        for &w in adj.of(v) {
            let w = w as usize;
            if dist(pos[w], pos[start]) <= radius && seen.insert(w) {
                out.push(w);
                queue.push_back(w);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes::icosphere;

    #[test]
    fn displaced_ends_come_back_at_any_scale() {
        let a = icosphere(3);
        let mut b = a.clone();
        for x in &mut b.positions {
            *x = crate::mesh::scale(*x, 2.5);
        }
        let truth: Vec<usize> = (0..a.vertex_count()).step_by(9).collect();
        let adj = topology::vertex_neighbors(&a);
        let mut m: Vec<Match> = truth
            .iter()
            .map(|&v| Match {
                a: v,
                b: v,
                score: 1.0,
            })
            .collect();
        // Push every fourth B end to a neighbour, every fifth A end too.
        for (k, x) in m.iter_mut().enumerate() {
            if k % 4 == 0 {
                x.b = adj.of(x.b)[0] as usize;
            }
            if k % 5 == 1 {
                x.a = adj.of(x.a)[0] as usize;
            }
        }
        // Two mean edges: every neighbour of an icosphere vertex is within reach.
        let p = PolishParams {
            radius: 2.0,
            ..PolishParams::default()
        };
        polish(&a, &b, &mut m, &p);
        let right = m.iter().filter(|x| x.a == x.b).count();
        assert!(right * 10 >= m.len() * 9, "{right} of {} back", m.len());
    }

    #[test]
    fn too_few_matches_are_left_alone() {
        let a = icosphere(2);
        let mut m = vec![
            Match {
                a: 0,
                b: 1,
                score: 1.0,
            };
            3
        ];
        assert_eq!(polish(&a, &a, &mut m, &PolishParams::default()), 0);
        assert_eq!(m[0].b, 1);
    }
}
