//! A match-quality figure that needs no ground truth: the paper's Eq. 8.
//!
//! For a matched pair `i = (i1, i2)`, take the matched pair `j` whose `j1` is nearest to
//! `i1` (geodesically, on shape A) and compare the two geodesic distances:
//! `error(i) = |d(i1, j1) - d(i2, j2)| / ē`, with `ē` the mean edge length. An isometric
//! deformation keeps geodesics, so correct matches give small errors and a wrong match
//! gives an error of the order of the distance to its neighbour. The figure reported is
//! the mean over all pairs.
//!
//! Geodesics are approximated by shortest paths along mesh edges (Dijkstra), which
//! overestimates true geodesics (edge paths zig-zag; not measured here) but does so alike on both shapes;
//! the searches stop as soon as the wanted vertex is settled, so they stay local.
//!
//! ```
//! use hkt_track::mesh::shapes;
//! use hkt_track::tracks::quality::{eq8_error, Geodesics};
//! let m = shapes::icosphere(2);
//! let pairs: Vec<(usize, usize)> = (0..m.vertex_count()).step_by(7).map(|v| (v, v)).collect();
//! let (mut ga, mut gb) = (Geodesics::new(&m), Geodesics::new(&m));
//! let q = eq8_error(&mut ga, &mut gb, &pairs).unwrap();
//! assert!(q.mean < 1e-12); // identical shapes, identity matches
//! ```

use serde::{Deserialize, Serialize};

use crate::features::{Dijkstra, Graph};
use crate::mesh::Mesh;

/// The Eq. 8 figure for one set of matches.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Eq8 {
    /// Mean error in units of the mean edge length.
    pub mean: f64,
    /// Pairs that entered the mean (pairs whose neighbour lies in another component on
    /// one of the shapes are skipped).
    pub pairs: usize,
}

/// Edge graph of a mesh plus reusable Dijkstra buffers (no allocation per search). The
/// graph and the search are the feature detector's ([`crate::features::Graph`],
/// [`crate::features::Dijkstra`]); this adds the mean edge length Eq. 8 divides by.
#[derive(Clone, Debug)]
pub struct Geodesics {
    graph: Graph,
    search: Dijkstra,
    mean_edge: f64,
}

impl Geodesics {
    /// Build the edge graph of `mesh`.
    pub fn new(mesh: &Mesh) -> Self {
        let graph = Graph::new(mesh);
        let search = Dijkstra::new(graph.vertex_count());
        Self {
            graph,
            search,
            mean_edge: mesh.mean_edge_length(),
        }
    }

    /// Mean edge length of the mesh.
    pub fn mean_edge_length(&self) -> f64 {
        self.mean_edge
    }

    /// Number of vertices of the graph.
    pub fn vertex_count(&self) -> usize {
        self.graph.vertex_count()
    }

    /// Dijkstra from `source`, settling vertices in order of distance until `stop`
    /// returns true for a settled vertex other than `source`; returns it and its distance.
    pub fn search(
        &mut self,
        source: usize,
        mut stop: impl FnMut(usize) -> bool,
    ) -> Option<(usize, f64)> {
        if source >= self.graph.vertex_count() {
            return None;
        }
        let mut found = None;
        self.search
            .run(&self.graph, &[source], f64::INFINITY, |v, d| {
                if v != source && stop(v) {
                    found = Some((v, d));
                    return false;
                }
                true
            });
        found
    }
}

/// Eq. 8 mean error of `pairs` (vertex of A, vertex of B), in mean edge lengths
/// (the mean of both shapes' mean edge lengths). `None` with fewer than two pairs.
pub fn eq8_error(a: &mut Geodesics, b: &mut Geodesics, pairs: &[(usize, usize)]) -> Option<Eq8> {
    if pairs.len() < 2 {
        return None;
    }
    let n_a = a.vertex_count();
    // Vertex of A -> index of its pair (one per vertex; later duplicates ignored).
    let mut pair_of = vec![u32::MAX; n_a];
    for (k, &(i1, _)) in pairs.iter().enumerate() {
        if i1 < n_a && pair_of[i1] == u32::MAX {
            pair_of[i1] = k as u32;
        }
    }
    let ebar = 0.5 * (a.mean_edge_length() + b.mean_edge_length());
    if ebar.is_nan() || ebar <= 0.0 {
        return None;
    }
    let mut sum = 0.0;
    let mut used = 0usize;
    for &(i1, i2) in pairs {
        let Some((j1, d1)) = a.search(i1, |v| pair_of[v] != u32::MAX) else {
            continue;
        };
        let j2 = pairs[pair_of[j1] as usize].1;
        let d2 = if j2 == i2 {
            0.0
        } else {
            match b.search(i2, |v| v == j2) {
                Some((_, d)) => d,
                None => continue,
            }
        };
        sum += (d1 - d2).abs() / ebar;
        used += 1;
    }
    (used > 0).then(|| Eq8 {
        mean: sum / used as f64,
        pairs: used,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;

    #[test]
    fn dijkstra_on_a_grid_matches_manhattan_like_paths() {
        let m = shapes::grid(4, 4);
        let mut g = Geodesics::new(&m);
        // Opposite corner of a 4x4 grid of unit squares whose diagonals run the same way:
        // the diagonal path is 4*sqrt(2).
        let last = m.vertex_count() - 1;
        let (v, d) = g.search(0, |v| v == last).unwrap();
        assert_eq!(v, last);
        assert!((d - 4.0 * 2f64.sqrt()).abs() < 1e-12, "distance {d}");
    }

    #[test]
    fn wrong_matches_raise_the_error() {
        let m = shapes::icosphere(3);
        let n = m.vertex_count();
        let good: Vec<(usize, usize)> = (0..n).step_by(23).map(|v| (v, v)).collect();
        let mut bad = good.clone();
        // Swap the partners of far-apart pairs.
        let len = bad.len();
        for k in 0..len / 2 {
            let t = bad[k].1;
            bad[k].1 = bad[len - 1 - k].1;
            bad[len - 1 - k].1 = t;
        }
        let mut ga = Geodesics::new(&m);
        let mut gb = Geodesics::new(&m);
        let qg = eq8_error(&mut ga, &mut gb, &good).unwrap();
        let qb = eq8_error(&mut ga, &mut gb, &bad).unwrap();
        assert!(qg.mean < 1e-12);
        assert!(
            qb.mean > 1.0,
            "swapped matches should cost edges, got {}",
            qb.mean
        );
        assert_eq!(qg.pairs, good.len());
    }

    #[test]
    fn scaled_shape_is_not_isometric() {
        let a = shapes::icosphere(2);
        let mut b = a.clone();
        for p in &mut b.positions {
            *p = [p[0] * 1.5, p[1] * 1.5, p[2] * 1.5];
        }
        let pairs: Vec<(usize, usize)> = (0..a.vertex_count()).step_by(5).map(|v| (v, v)).collect();
        let q = eq8_error(&mut Geodesics::new(&a), &mut Geodesics::new(&b), &pairs).unwrap();
        assert!(q.mean > 0.1, "{}", q.mean);
    }
}
