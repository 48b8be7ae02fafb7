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
//! overestimates true geodesics by a few percent but does so consistently on both shapes;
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

use std::cmp::{Ordering, Reverse};
use std::collections::BinaryHeap;

use serde::{Deserialize, Serialize};

use crate::mesh::{dist, Mesh};

/// The Eq. 8 figure for one set of matches.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Eq8 {
    /// Mean error in units of the mean edge length.
    pub mean: f64,
    /// Pairs that entered the mean (pairs whose neighbour lies in another component on
    /// one of the shapes are skipped).
    pub pairs: usize,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Item(f64, u32);
impl Eq for Item {}
impl PartialOrd for Item {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Item {
    fn cmp(&self, other: &Self) -> Ordering {
        self.0.total_cmp(&other.0).then(self.1.cmp(&other.1))
    }
}

/// Edge graph of a mesh plus reusable Dijkstra buffers (no allocation per search).
#[derive(Clone, Debug)]
pub struct Geodesics {
    offsets: Vec<usize>,
    neighbours: Vec<u32>,
    lengths: Vec<f64>,
    mean_edge: f64,
    dist: Vec<f64>,
    touched: Vec<u32>,
    heap: BinaryHeap<Reverse<Item>>,
}

impl Geodesics {
    /// Build the edge graph of `mesh`.
    pub fn new(mesh: &Mesh) -> Self {
        let n = mesh.vertex_count();
        let mut edges: Vec<(u32, u32)> = Vec::with_capacity(mesh.face_count() * 6);
        for f in &mesh.faces {
            for (a, b) in [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])] {
                edges.push((a, b));
                edges.push((b, a));
            }
        }
        edges.sort_unstable();
        edges.dedup();
        let mut offsets = vec![0usize; n + 1];
        for &(a, _) in &edges {
            offsets[a as usize + 1] += 1;
        }
        for i in 0..n {
            offsets[i + 1] += offsets[i];
        }
        let neighbours: Vec<u32> = edges.iter().map(|&(_, b)| b).collect();
        let lengths: Vec<f64> = edges
            .iter()
            .map(|&(a, b)| dist(mesh.positions[a as usize], mesh.positions[b as usize]))
            .collect();
        Self {
            offsets,
            neighbours,
            lengths,
            mean_edge: mesh.mean_edge_length(),
            dist: vec![f64::INFINITY; n],
            touched: Vec::new(),
            heap: BinaryHeap::new(),
        }
    }

    /// Mean edge length of the mesh.
    pub fn mean_edge_length(&self) -> f64 {
        self.mean_edge
    }

    fn reset(&mut self) {
        for &v in &self.touched {
            self.dist[v as usize] = f64::INFINITY;
        }
        self.touched.clear();
        self.heap.clear();
    }

    /// Dijkstra from `source`, settling vertices in order of distance until `stop`
    /// returns true for a settled vertex other than `source`; returns it and its distance.
    pub fn search(
        &mut self,
        source: usize,
        mut stop: impl FnMut(usize) -> bool,
    ) -> Option<(usize, f64)> {
        self.reset();
        if source >= self.dist.len() {
            return None;
        }
        self.dist[source] = 0.0;
        self.touched.push(source as u32);
        self.heap.push(Reverse(Item(0.0, source as u32)));
        while let Some(Reverse(Item(d, v))) = self.heap.pop() {
            let v = v as usize;
            if d > self.dist[v] {
                continue; // stale entry
            }
            if v != source && stop(v) {
                return Some((v, d));
            }
            for e in self.offsets[v]..self.offsets[v + 1] {
                let w = self.neighbours[e] as usize;
                let nd = d + self.lengths[e];
                if nd < self.dist[w] {
                    if self.dist[w].is_infinite() {
                        self.touched.push(w as u32);
                    }
                    self.dist[w] = nd;
                    self.heap.push(Reverse(Item(nd, w as u32)));
                }
            }
        }
        None
    }
}

/// Eq. 8 mean error of `pairs` (vertex of A, vertex of B), in mean edge lengths
/// (the mean of both shapes' mean edge lengths). `None` with fewer than two pairs.
pub fn eq8_error(a: &mut Geodesics, b: &mut Geodesics, pairs: &[(usize, usize)]) -> Option<Eq8> {
    if pairs.len() < 2 {
        return None;
    }
    let n_a = a.dist.len();
    // Vertex of A -> index of its pair (one per vertex; later duplicates ignored).
    let mut pair_of = vec![u32::MAX; n_a];
    for (k, &(i1, _)) in pairs.iter().enumerate() {
        if i1 < n_a && pair_of[i1] == u32::MAX {
            pair_of[i1] = k as u32;
        }
    }
    let ebar = 0.5 * (a.mean_edge + b.mean_edge);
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
