//! Upper level of the matching hierarchy: cluster centres and feature clusters.
//!
//! Centres are the local extrema (maxima *and* minima, so the arbitrary sign of an
//! eigenfunction does not matter) of the first two non-trivial eigenfunctions over a
//! geodesic ball of radius `centre_radius * sqrt(A)`, pooled over both functions (so
//! their order does not matter either). Near-duplicates closer than
//! `centre_separation * sqrt(A)` are dropped, keeping the one with the larger
//! `|phi~|` (area-normalised, so comparable between the two functions), ties by vertex.
//! Each feature joins the centre with the largest heat kernel to it.

use crate::features::{Dijkstra, Graph, NormalSpectrum};

/// Cluster centres (vertices), strongest first.
#[allow(clippy::needless_range_loop)] // v indexes several per-vertex tables
pub fn centres(
    ns: &NormalSpectrum,
    g: &Graph,
    bdist: &[f64],
    radius: f64,
    separation: f64,
    len_unit: f64,
) -> Vec<usize> {
    let n = ns.vertex_count();
    if ns.k < 3 || n == 0 {
        return Vec::new();
    }
    let mut dj = Dijkstra::new(n);
    let mut cands: Vec<(f64, usize)> = Vec::new();
    let r = radius * len_unit;
    for l in [1usize, 2] {
        for sign in [1.0f64, -1.0] {
            let f = |v: usize| sign * ns.phi[v * ns.k + l];
            for v in 0..n {
                let fv = f(v);
                if fv <= 0.0 || g.neighbors(v).any(|(u, _)| f(u) >= fv) {
                    continue;
                }
                let mut is_max = true;
                dj.run(g, &[v], r, |u, _| {
                    if u != v && f(u) >= fv {
                        is_max = false;
                        return false;
                    }
                    true
                });
                // A centre right on the scan boundary is where the scan was cut, not an
                // end of the body; it still counts (the tensor decides) unless it is the
                // boundary vertex itself.
                if is_max && bdist[v] > 0.0 {
                    cands.push((fv, v));
                }
            }
        }
    }
    cands.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
    let sep = separation * len_unit;
    let mut blocked = vec![false; n];
    let mut out = Vec::new();
    for (_, v) in cands {
        if blocked[v] {
            continue;
        }
        out.push(v);
        dj.run(g, &[v], sep, |u, _| {
            blocked[u] = true;
            true
        });
    }
    out
}

/// Index into `centres` of the centre with the largest heat kernel at `tau` to each of
/// `vertices`.
pub fn assign(ns: &NormalSpectrum, centres: &[usize], vertices: &[usize], tau: f64) -> Vec<usize> {
    let w = ns.weights(tau);
    vertices
        .iter()
        .map(|&v| {
            let mut best = (f64::NEG_INFINITY, 0usize);
            for (ci, &c) in centres.iter().enumerate() {
                let h = ns.kernel(&w, tau, ns.row(v), ns.row(c));
                if h > best.0 {
                    best = (h, ci);
                }
            }
            best.1
        })
        .collect()
}
