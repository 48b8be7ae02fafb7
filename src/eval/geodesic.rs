//! Geodesic distances by the heat method (Crane, Weischedel and Wardetzky 2013).
//!
//! Three steps per source: (1) diffuse heat for a short time, `(M + t L) u = delta` with
//! `t = h^2` (`h` the mean edge length); (2) take the normalised negative gradient
//! `X = -grad u / |grad u|` on every face; (3) solve the Poisson problem `L phi = -div X`
//! (L positive semi-definite, so the sign flips against Crane's `Delta phi = div X`).
//! Where the heat at `t = h^2` has decayed below rounding noise (far from the source), the
//! direction of step (2) comes from the heat at a longer time (`16 t`, `256 t`), see
//! `HEAT_FLOOR`.
//! Both matrices are factored once by sparse Cholesky in [`GeodesicSolver::new`]; each
//! source then costs two pairs of triangular solves, and many sources are solved as the
//! columns of one right-hand side.
//!
//! The cotangent Laplacian is assembled here from the same per-face cotangents that the
//! divergence uses, rather than taken from `operators::stiffness`: the Poisson step is only
//! consistent when `L` and `div` share their weights exactly, and the operator stage may
//! clamp or robustify its weights for badly shaped input.
//!
//! `L` is singular (constants per connected component), so the Poisson right-hand side is
//! projected onto the range of `L` per component and a tiny multiple of `M` is added before
//! factoring. Distances are shifted so that the source sits at zero; vertices in other
//! components than the source get `f64::INFINITY`.
//!
//! ```
//! use hkt_track::eval::geodesic::GeodesicSolver;
//! use hkt_track::mesh::shapes;
//! let sphere = shapes::icosphere(3);
//! let solver = GeodesicSolver::new(&sphere).unwrap();
//! let d = solver.distances_from(0);
//! // The antipode of vertex 0 on the unit sphere is pi away.
//! let far = d.iter().cloned().fold(0.0, f64::max);
//! assert!((far - std::f64::consts::PI).abs() < 0.1);
//! ```

// Index loops over several parallel per-vertex arrays read clearer than zipped iterators.
#![allow(clippy::needless_range_loop)]

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::Llt;
use faer::sparse::{SparseColMat, Triplet};
use faer::{Mat, Side};

use super::{EvalError, SurfacePoint};
use crate::mesh::{cross, dot, norm, scale, sub, Mesh};

/// Per-face data the gradient and divergence need, precomputed once.
#[derive(Clone, Copy, Debug)]
struct FaceGeom {
    /// Vertex indices.
    v: [usize; 3],
    /// Gradient basis: grad u = sum_k u[v[k]] * g[k]  (g[k] = N x e_k / (2A), e_k opposite k).
    g: [[f64; 3]; 3],
    /// Edge vectors from corner k: e1[k] = p[k+1] - p[k], e2[k] = p[k+2] - p[k].
    e1: [[f64; 3]; 3],
    e2: [[f64; 3]; 3],
    /// Cotangent of the angle at each corner.
    cot: [f64; 3],
}

/// Heat levels: times `h^2`, `HEAT_STEP h^2`, ... (`h` the mean edge length).
const HEAT_LEVELS: usize = 3;
/// Ratio of successive heat times (4x the diffusion length).
const HEAT_STEP: f64 = 16.0;
/// A face takes its direction from the shortest heat time whose heat on all its corners
/// exceeds this share of that time's peak. Far from the source the heat at `t = h^2`
/// decays like `exp(-d / h)`: some 40 edges away it is below the solves' rounding error,
/// its gradient points anywhere, and the Poisson step integrated those directions into
/// distances that fell below the Euclidean distance or to zero (on the 12k-vertex body
/// 18 % of vertex pairs below 0.95x Euclidean, one source with 9751 of 12272 vertices at
/// zero). Longer times carry the direction there (their gradients are smoother but
/// still point along the geodesics).
const HEAT_FLOOR: f64 = 1e-9;

/// Factored heat-method solver for one mesh; reuse it for many sources.
pub struct GeodesicSolver {
    n: usize,
    faces: Vec<FaceGeom>,
    /// Heat systems at times `t * HEAT_STEP^k`, k = 0..HEAT_LEVELS (see [`HEAT_FLOOR`]).
    heat: Vec<Llt<usize, f64>>,
    poisson: Llt<usize, f64>,
    /// Connected component of every vertex (isolated vertices get their own).
    component: Vec<usize>,
    /// Lumped (barycentric) mass per vertex.
    mass: Vec<f64>,
    /// Total mass per component, for the range projection.
    component_mass: Vec<f64>,
    /// Diffusion time used (h^2).
    t: f64,
    mean_edge: f64,
    /// Max relative residual of the two linear systems on the self-check source.
    self_check_residual: f64,
}

impl std::fmt::Debug for GeodesicSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GeodesicSolver")
            .field("vertices", &self.n)
            .field("faces", &self.faces.len())
            .field("t", &self.t)
            .field("self_check_residual", &self.self_check_residual)
            .finish()
    }
}

impl GeodesicSolver {
    /// Assemble and factor the heat and Poisson systems of `mesh`, then verify one solve.
    ///
    /// Fails when the mesh has no faces, has non-finite coordinates, or when a
    /// factorisation or the residual self-check fails.
    pub fn new(mesh: &Mesh) -> Result<Self, EvalError> {
        let n = mesh.vertex_count();
        if mesh.faces.is_empty() || n == 0 {
            return Err(EvalError::Geodesic("mesh has no faces".into()));
        }
        if mesh
            .positions
            .iter()
            .any(|p| !p.iter().all(|c| c.is_finite()))
        {
            return Err(EvalError::Geodesic(
                "mesh has non-finite coordinates".into(),
            ));
        }
        let mut faces = Vec::with_capacity(mesh.face_count());
        let mut mass = vec![0.0; n];
        // Lower-triangle triplets of L (off-diagonal) and its diagonal, accumulated.
        let mut off: Vec<(usize, usize, f64)> = Vec::with_capacity(3 * mesh.face_count());
        let mut diag_l = vec![0.0; n];
        let mut edge_sum = 0.0;
        for f in 0..mesh.face_count() {
            let [a, b, c] = mesh.faces[f];
            let v = [a as usize, b as usize, c as usize];
            if v.iter().any(|&i| i >= n) {
                return Err(EvalError::Geodesic(format!(
                    "face {f} refers to vertex beyond {n}"
                )));
            }
            let p = [
                mesh.positions[v[0]],
                mesh.positions[v[1]],
                mesh.positions[v[2]],
            ];
            let nrm2 = cross(sub(p[1], p[0]), sub(p[2], p[0]));
            let twice_area = norm(nrm2);
            for k in 0..3 {
                edge_sum += norm(sub(p[(k + 1) % 3], p[k]));
            }
            if twice_area <= 0.0 || !twice_area.is_finite() {
                // A degenerate face carries no area and no gradient; skipping it keeps the
                // matrices finite (its vertices stay connected through other faces, or end up
                // isolated and regularised below).
                continue;
            }
            let unit_n = scale(nrm2, 1.0 / twice_area);
            let mut g = [[0.0; 3]; 3];
            let mut e1 = [[0.0; 3]; 3];
            let mut e2 = [[0.0; 3]; 3];
            let mut cot = [0.0; 3];
            for k in 0..3 {
                let k1 = (k + 1) % 3;
                let k2 = (k + 2) % 3;
                // Edge opposite corner k, counter-clockwise: p[k1] -> p[k2].
                let opp = sub(p[k2], p[k1]);
                g[k] = scale(cross(unit_n, opp), 1.0 / twice_area);
                e1[k] = sub(p[k1], p[k]);
                e2[k] = sub(p[k2], p[k]);
                // cot of the angle at k = (e1 . e2) / |e1 x e2|.
                cot[k] = dot(e1[k], e2[k]) / twice_area;
            }
            for k in 0..3 {
                mass[v[k]] += twice_area / 6.0;
                // The edge opposite corner k joins v[k1], v[k2] with weight cot[k] / 2.
                let (i, j) = (v[(k + 1) % 3], v[(k + 2) % 3]);
                let w = 0.5 * cot[k];
                diag_l[i] += w;
                diag_l[j] += w;
                let (r, c) = if i > j { (i, j) } else { (j, i) };
                off.push((r, c, -w));
            }
            faces.push(FaceGeom { v, g, e1, e2, cot });
        }
        if faces.is_empty() {
            return Err(EvalError::Geodesic("every face is degenerate".into()));
        }
        let mean_edge = edge_sum / (3 * mesh.face_count()) as f64;
        let t = mean_edge * mean_edge;
        let mean_mass = mass.iter().sum::<f64>() / n as f64;
        // Isolated vertices have empty rows; a diagonal floor far below any real entry
        // keeps both systems positive definite without changing connected rows.
        let floor = 1e-12 * mean_mass.max(f64::MIN_POSITIVE);
        let eps = 1e-10 / t;

        let build = |l_scale: f64, m_scale: f64| -> Result<Llt<usize, f64>, EvalError> {
            let mut trip: Vec<Triplet<usize, usize, f64>> = Vec::with_capacity(off.len() + n);
            for &(r, c, w) in &off {
                trip.push(Triplet::new(r, c, l_scale * w));
            }
            for i in 0..n {
                trip.push(Triplet::new(
                    i,
                    i,
                    l_scale * diag_l[i] + m_scale * mass[i] + floor,
                ));
            }
            let a = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &trip)
                .map_err(|e| EvalError::Geodesic(format!("sparse assembly: {e:?}")))?;
            a.sp_cholesky(Side::Lower)
                .map_err(|e| EvalError::Geodesic(format!("sparse Cholesky: {e:?}")))
        };
        let heat = (0..HEAT_LEVELS)
            .map(|k| build(t * HEAT_STEP.powi(k as i32), 1.0))
            .collect::<Result<Vec<_>, _>>()?;
        let poisson = build(1.0, eps)?;
        // Supernodal factors run faer's dense kernels (see crate::vzero).
        crate::vzero::clear();

        let component = components(n, &mesh.faces);
        let ncomp = component.iter().copied().max().map_or(0, |m| m + 1);
        let mut component_mass = vec![0.0; ncomp];
        for i in 0..n {
            component_mass[component[i]] += mass[i];
        }
        let mut solver = Self {
            n,
            faces,
            heat,
            poisson,
            component,
            mass,
            component_mass,
            t,
            mean_edge,
            self_check_residual: f64::NAN,
        };
        solver.self_check_residual = solver.self_check(&off, &diag_l, eps, floor);
        if solver.self_check_residual.is_nan() || solver.self_check_residual >= 1e-6 {
            return Err(EvalError::Geodesic(format!(
                "linear solves did not verify: relative residual {:.3e}",
                solver.self_check_residual
            )));
        }
        Ok(solver)
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.n
    }

    /// Mean edge length of the mesh (`h`; the diffusion time is `h^2`).
    pub fn mean_edge_length(&self) -> f64 {
        self.mean_edge
    }

    /// Max relative residual of the heat and Poisson solves measured at construction.
    pub fn self_check_residual(&self) -> f64 {
        self.self_check_residual
    }

    /// Connected component of each vertex.
    pub fn components(&self) -> &[usize] {
        &self.component
    }

    /// Geodesic distance from vertex `source` to every vertex.
    pub fn distances_from(&self, source: usize) -> Vec<f64> {
        self.distances_from_point(&SurfacePoint::vertex(source as u32))
    }

    /// Geodesic distance from a surface point to every vertex.
    pub fn distances_from_point(&self, source: &SurfacePoint) -> Vec<f64> {
        let mut out = self.distances_from_points(std::slice::from_ref(source));
        out.pop().unwrap_or_default()
    }

    /// Geodesic distances from many sources at once (one right-hand-side column each,
    /// so the factor is traversed once per batch). `out[s][v]` = distance from source `s`
    /// to vertex `v`.
    pub fn distances_from_points(&self, sources: &[SurfacePoint]) -> Vec<Vec<f64>> {
        let mut out = Vec::with_capacity(sources.len());
        // Narrow batches: the solves are memory-bound, and on the 12k body 64 columns at
        // once cost ~3.5 ms per source against ~2.4 ms in batches of 8
        // (examples/eval_table.rs).
        const BATCH: usize = 8;
        for chunk in sources.chunks(BATCH) {
            let phi = self.solve_batch(chunk);
            for (s, src) in chunk.iter().enumerate() {
                let col = phi.col(s);
                let comp = self.component[src.verts[0] as usize];
                let at_source = src.interpolate(|v| col[v]);
                let d: Vec<f64> = (0..self.n)
                    .map(|v| {
                        if self.component[v] == comp {
                            (col[v] - at_source).max(0.0)
                        } else {
                            f64::INFINITY
                        }
                    })
                    .collect();
                out.push(d);
            }
        }
        out
    }

    /// Heat step, normalised gradient, divergence, Poisson step for a batch of sources;
    /// returns phi (unshifted), one column per source.
    fn solve_batch(&self, sources: &[SurfacePoint]) -> Mat<f64> {
        let m = sources.len();
        let mut u = Mat::<f64>::zeros(self.n, m);
        for (s, src) in sources.iter().enumerate() {
            for k in 0..3 {
                let v = src.verts[k] as usize;
                if v < self.n {
                    u[(v, s)] += src.bary[k];
                }
            }
        }
        let us: Vec<Mat<f64>> = self
            .heat
            .iter()
            .map(|h| {
                let mut x = u.clone();
                h.solve_in_place(x.as_mut());
                x
            })
            .collect();
        crate::vzero::clear();
        let mut div = Mat::<f64>::zeros(self.n, m);
        for s in 0..m {
            let cols: Vec<_> = us.iter().map(|x| x.col(s)).collect();
            // Per level, the heat below which its gradient is rounding noise.
            let floors: Vec<f64> = cols
                .iter()
                .map(|c| HEAT_FLOOR * c.iter().fold(0.0f64, |a, &x| a.max(x)))
                .collect();
            let mut dcol = div.col_mut(s);
            for f in &self.faces {
                // The shortest time whose heat is well above its noise floor on the whole
                // face (the longest where none is).
                let level = (0..cols.len())
                    .find(|&l| f.v.iter().all(|&v| cols[l][v] > floors[l]))
                    .unwrap_or(cols.len() - 1);
                let ucol = cols[level];
                let mut gr = [0.0; 3];
                for k in 0..3 {
                    let uk = ucol[f.v[k]];
                    for c in 0..3 {
                        gr[c] += uk * f.g[k][c];
                    }
                }
                let l = norm(gr);
                if l <= 0.0 || !l.is_finite() {
                    // No heat reached this face (another component): no direction.
                    continue;
                }
                let x = scale(gr, -1.0 / l);
                for k in 0..3 {
                    let k1 = (k + 1) % 3;
                    let k2 = (k + 2) % 3;
                    // The angle opposite e1 (p[k] -> p[k1]) sits at k2, opposite e2 at k1.
                    dcol[f.v[k]] +=
                        0.5 * (f.cot[k2] * dot(f.e1[k], x) + f.cot[k1] * dot(f.e2[k], x));
                }
            }
            // Project out the part outside range(L): per component, div must sum to zero
            // (it need not on open meshes, where flux leaves through the boundary).
            let mut sums = vec![0.0; self.component_mass.len()];
            for i in 0..self.n {
                sums[self.component[i]] += dcol[i];
            }
            for i in 0..self.n {
                let c = self.component[i];
                if self.component_mass[c] > 0.0 {
                    dcol[i] -= sums[c] * self.mass[i] / self.component_mass[c];
                }
            }
            // L phi = -div X with the positive semi-definite L.
            for i in 0..self.n {
                dcol[i] = -dcol[i];
            }
        }
        self.poisson.solve_in_place(div.as_mut());
        crate::vzero::clear();
        div
    }

    /// Solve both systems for vertex 0 and return the worse relative residual.
    fn self_check(&self, off: &[(usize, usize, f64)], diag_l: &[f64], eps: f64, floor: f64) -> f64 {
        let n = self.n;
        let apply = |l_scale: f64, m_scale: f64, x: &[f64]| -> Vec<f64> {
            let mut y: Vec<f64> = (0..n)
                .map(|i| (l_scale * diag_l[i] + m_scale * self.mass[i] + floor) * x[i])
                .collect();
            for &(r, c, w) in off {
                y[r] += l_scale * w * x[c];
                y[c] += l_scale * w * x[r];
            }
            y
        };
        let rel = |a: &[f64], b: &[f64]| -> f64 {
            let num: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
            let den: f64 = b.iter().map(|y| y * y).sum();
            (num / den.max(f64::MIN_POSITIVE)).sqrt()
        };
        let mut rhs = vec![0.0; n];
        rhs[0] = 1.0;
        let mut x = Mat::<f64>::zeros(n, 1);
        x[(0, 0)] = 1.0;
        self.heat[0].solve_in_place(x.as_mut());
        let xs: Vec<f64> = (0..n).map(|i| x[(i, 0)]).collect();
        let r1 = rel(&apply(self.t, 1.0, &xs), &rhs);
        // Poisson system with a generic right-hand side.
        // The right-hand side is projected onto range(L) per component, as in real use.
        let mut b: Vec<f64> = (0..n)
            .map(|i| ((i * 7919) % 101) as f64 / 101.0 - 0.5)
            .collect();
        let mut sums = vec![0.0; self.component_mass.len()];
        for i in 0..n {
            sums[self.component[i]] += b[i];
        }
        for i in 0..n {
            let c = self.component[i];
            if self.component_mass[c] > 0.0 {
                b[i] -= sums[c] * self.mass[i] / self.component_mass[c];
            }
        }
        let mut y = Mat::<f64>::zeros(n, 1);
        for i in 0..n {
            y[(i, 0)] = b[i];
        }
        self.poisson.solve_in_place(y.as_mut());
        let ys: Vec<f64> = (0..n).map(|i| y[(i, 0)]).collect();
        let r2 = rel(&apply(1.0, eps, &ys), &b);
        r1.max(r2)
    }
}

/// Connected components of the face graph; vertices used by no face are their own.
/// Labels in order of each component's lowest vertex ([`crate::mesh::topology::components`]).
pub fn components(n: usize, faces: &[[u32; 3]]) -> Vec<usize> {
    let (_, labels) = crate::mesh::topology::component_labels(n, faces);
    labels.into_iter().map(|l| l as usize).collect()
}
