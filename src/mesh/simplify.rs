//! Simplification of dense frames by quadric-error half-edge collapses.
//!
//! Capture rigs write frames of 10^5–10^6 vertices; the spectrum costs grow faster than
//! the vertex count (docs/measurements.md: 0.2 s at 11.6k vertices, 3–4 s at 104k, k =
//! 100) and heat-kernel features at the tracker's diffusion times do not need that
//! density. [`simplify`] brings a mesh down to a target vertex count by collapsing edges
//! in the order of Garland and Heckbert's quadric error, each a *half-edge* collapse: one
//! end is removed and the other stays where it is. So the result's vertices are a subset
//! of the input's, with the file's positions and [`Mesh::source_index`], and every output
//! of the program still names vertices of the input file.
//!
//! A collapse is refused when it would change the topology or spoil the triangles:
//! - the two ends must share exactly the neighbours of the faces on their edge (the link
//!   condition), so the surface stays manifold and no hole closes;
//! - a boundary vertex only moves along its boundary (onto a neighbour on the same
//!   boundary edge), so the scan's outline keeps its vertices' positions; boundary edges
//!   also carry a quadric that penalises moving the outline sideways;
//! - no remaining face may flip (its normal turning by more than 60 degrees) or become a
//!   sliver (shape quality `4 sqrt(3) A / sum(l^2)` below [`SimplifyParams::min_quality`],
//!   1 for an equilateral triangle);
//! - non-manifold vertices are left alone.
//!
//! The collapses run in passes of independent collapses in cost order ([`simplify`]).
//! Ties are broken by vertex index, so the same input gives the same output.
//!
//! ```
//! use hkt_track::mesh::{shapes, simplify::{simplify, SimplifyParams}};
//! let sphere = shapes::icosphere(4); // 2,562 vertices
//! let out = simplify(&sphere, &SimplifyParams { target_vertices: 600, ..Default::default() });
//! assert!(out.mesh.vertex_count() <= 600);
//! // Kept vertices sit where they were in the input.
//! let v = 7;
//! let src = out.mesh.source_index[v] as usize;
//! assert_eq!(out.mesh.positions[v], sphere.positions[src]);
//! ```

use std::cmp::Ordering;

use super::{cross, dot, norm, sub, Mesh};

/// Meshes above this many vertices get a hint to simplify them where simplification is
/// off (the tracker once a run, `match` per scan): the spectrum of an 88k-vertex capture
/// took 13 times as long as at 10k vertices.
pub const DENSE_HINT_VERTICES: usize = 50_000;

/// Parameters of [`simplify`] (the `[mesh.simplify]` section of the configuration).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimplifyParams {
    /// Meshes with more vertices than this are simplified to this many (or as close as
    /// the rules allow); 0: never.
    pub target_vertices: usize,
    /// Smallest shape quality of a triangle a collapse may create (0..1).
    pub min_quality: f64,
    /// Weight of the boundary-edge quadrics relative to the face quadrics.
    pub boundary_weight: f64,
}

impl Default for SimplifyParams {
    fn default() -> Self {
        Self {
            target_vertices: 0,
            min_quality: 0.15,
            boundary_weight: 10.0,
        }
    }
}

impl SimplifyParams {
    /// Whether a mesh of `vertices` vertices is simplified (the target is set and below
    /// it); [`simplify`] returns any other mesh unchanged.
    pub fn applies_to(&self, vertices: usize) -> bool {
        self.target_vertices != 0 && vertices > self.target_vertices
    }

    /// The first out-of-range field, as (key, message).
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        if self.target_vertices != 0 && self.target_vertices < 100 {
            return Err((
                "target_vertices",
                format!(
                    "must be 0 (off) or at least 100, got {}",
                    self.target_vertices
                ),
            ));
        }
        if !(self.min_quality >= 0.0 && self.min_quality < 1.0) {
            return Err((
                "min_quality",
                format!("must be in [0, 1), got {}", self.min_quality),
            ));
        }
        if !(self.boundary_weight >= 0.0 && self.boundary_weight.is_finite()) {
            return Err((
                "boundary_weight",
                format!("must be finite and >= 0, got {}", self.boundary_weight),
            ));
        }
        Ok(())
    }
}

/// What [`simplify`] did.
#[derive(Clone, Debug)]
pub struct Simplified {
    /// The simplified mesh: a subset of the input's vertices (file positions and
    /// `source_index` kept), renumbered in their input order.
    pub mesh: Mesh,
    /// For each vertex of `mesh`, its index in the input mesh.
    pub kept: Vec<u32>,
    /// Collapses done.
    pub collapses: usize,
}

/// Symmetric 4x4 quadric stored as its 10 upper entries.
#[derive(Clone, Copy, Debug, Default)]
struct Quadric([f64; 10]);

impl Quadric {
    /// `w (n.x + d)^2` for the plane `n.x + d = 0` (n unit).
    fn plane(n: [f64; 3], d: f64, w: f64) -> Self {
        let [a, b, c] = n;
        Quadric([
            w * a * a,
            w * a * b,
            w * a * c,
            w * a * d,
            w * b * b,
            w * b * c,
            w * b * d,
            w * c * c,
            w * c * d,
            w * d * d,
        ])
    }

    /// `w (n.x + d)^2` for the plane through `point` with normal `normal` (any length);
    /// `None` for a zero or non-finite normal (a degenerate face or edge).
    fn through(point: [f64; 3], normal: [f64; 3], w: f64) -> Option<Self> {
        let len = norm(normal);
        if len.is_nan() || len <= 0.0 {
            return None;
        }
        let unit = [normal[0] / len, normal[1] / len, normal[2] / len];
        Some(Self::plane(unit, -dot(unit, point), w))
    }

    fn add(&mut self, o: &Quadric) {
        for (x, y) in self.0.iter_mut().zip(o.0.iter()) {
            *x += y;
        }
    }

    fn eval(&self, p: [f64; 3]) -> f64 {
        let q = &self.0;
        let [x, y, z] = p;
        q[0] * x * x
            + 2.0 * q[1] * x * y
            + 2.0 * q[2] * x * z
            + 2.0 * q[3] * x
            + q[4] * y * y
            + 2.0 * q[5] * y * z
            + 2.0 * q[6] * y
            + q[7] * z * z
            + 2.0 * q[8] * z
            + q[9]
    }
}

/// A candidate collapse `from -> to` with its cost.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    cost: f64,
    from: u32,
    to: u32,
}

impl Candidate {
    /// The cheapest first, then the lowest indices (a total order, so the result does
    /// not depend on the sort).
    fn order(&self, o: &Candidate) -> Ordering {
        self.cost
            .total_cmp(&o.cost)
            .then_with(|| self.from.cmp(&o.from))
            .then_with(|| self.to.cmp(&o.to))
    }
}

/// Shape quality `4 sqrt(3) A / (l1^2 + l2^2 + l3^2)` and the scaled normal.
fn quality(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> (f64, [f64; 3]) {
    let n = cross(sub(b, a), sub(c, a));
    let area = 0.5 * norm(n);
    let l = dot(sub(b, a), sub(b, a)) + dot(sub(c, b), sub(c, b)) + dot(sub(a, c), sub(a, c));
    let q = if l > 0.0 {
        4.0 * 3f64.sqrt() * area / l
    } else {
        0.0
    };
    (q, n)
}

/// The mesh being simplified. Between passes the removed vertices and dead faces are
/// dropped (so later passes run over small, dense arrays) and the vertex-to-face table
/// is rebuilt; within a pass the table is not updated, which is sound because a
/// collapse marks every vertex of the faces it changes as touched ([`State::collapse`])
/// and touched vertices take no further part in that pass.
struct State {
    pos: Vec<[f64; 3]>,
    /// Each vertex's index in the input mesh.
    orig: Vec<u32>,
    /// Live faces (dead ones are dropped at the end of each pass, order kept).
    faces: Vec<[u32; 3]>,
    face_alive: Vec<bool>,
    /// Faces around each vertex as of the start of the pass: `vf[vf_start[v]..vf_start[v + 1]]`.
    vf_start: Vec<u32>,
    vf: Vec<u32>,
    alive: Vec<bool>,
    boundary: Vec<bool>,
    locked: Vec<bool>,
    /// Pass number in which each vertex was last touched by a collapse.
    touched: Vec<u32>,
    pass: u32,
    quadric: Vec<Quadric>,
    /// `quadric[v]` at `pos[v]`, as of the start of the pass.
    self_cost: Vec<f64>,
    /// Marks of [`State::allowed`]: `near_to[w] == stamp` while checking a collapse
    /// onto `to` says that `w` is a neighbour of `to`, `near_from` the same for `from`
    /// (so the link condition needs no sorted neighbour lists; one fresh stamp a check).
    near_to: Vec<u32>,
    near_from: Vec<u32>,
    stamp: u32,
}

impl State {
    /// The vertex-to-face table of the live faces (a counting sort, so each vertex's
    /// faces are in face order and the table is one sequential array).
    fn build_fans(&mut self) {
        let n = self.alive.len();
        self.vf_start.clear();
        self.vf_start.resize(n + 1, 0);
        for t in &self.faces {
            for &w in t {
                self.vf_start[w as usize + 1] += 1;
            }
        }
        for v in 0..n {
            self.vf_start[v + 1] += self.vf_start[v];
        }
        self.vf.clear();
        self.vf.resize(self.faces.len() * 3, 0);
        let mut fill: Vec<u32> = self.vf_start[..n].to_vec();
        for (f, t) in self.faces.iter().enumerate() {
            for &w in t {
                self.vf[fill[w as usize] as usize] = f as u32;
                fill[w as usize] += 1;
            }
        }
        self.face_alive.clear();
        self.face_alive.resize(self.faces.len(), true);
    }

    fn fan(&self, v: u32) -> &[u32] {
        &self.vf[self.vf_start[v as usize] as usize..self.vf_start[v as usize + 1] as usize]
    }

    fn is_touched(&self, v: u32) -> bool {
        self.touched[v as usize] == self.pass
    }

    /// Neighbours of `v` (sorted, unique) into `out`.
    fn neighbours_into(&self, v: u32, out: &mut Vec<u32>) {
        out.clear();
        for &f in self.fan(v) {
            for &w in &self.faces[f as usize] {
                if w != v {
                    out.push(w);
                }
            }
        }
        out.sort_unstable();
        out.dedup();
    }

    /// The error of moving `from` onto `to`: `(Q_from + Q_to)(p_to)`, with `Q_to(p_to)`
    /// from [`State::self_cost`] (so the loop over a vertex's neighbours reads one
    /// quadric, not one per neighbour).
    fn cost(&self, from: &Quadric, to: u32) -> f64 {
        (self.self_cost[to as usize] + from.eval(self.pos[to as usize])).max(0.0)
    }

    /// Each vertex's own quadric at its position, for [`State::cost`] (valid for the
    /// untouched vertices of a pass: only a collapse's kept vertex changes its quadric).
    fn update_self_costs(&mut self) {
        self.self_cost.clear();
        self.self_cost
            .extend(self.quadric.iter().zip(&self.pos).map(|(q, &p)| q.eval(p)));
    }

    /// Whether `from -> to` keeps the mesh manifold, its outline and its triangles.
    fn allowed(&mut self, from: u32, to: u32, min_quality: f64) -> bool {
        let (fu, tu) = (from as usize, to as usize);
        if !self.alive[fu] || !self.alive[tu] || self.locked[fu] {
            return false;
        }
        // The faces on the edge and their third corners.
        let (mut shared, mut opposite) = (0usize, [u32::MAX; 2]);
        for &f in self.fan(from) {
            let t = self.faces[f as usize];
            if t.contains(&to) {
                if shared == 2 {
                    return false;
                }
                opposite[shared] = t
                    .into_iter()
                    .find(|&w| w != from && w != to)
                    .unwrap_or(from);
                shared += 1;
            }
        }
        if shared == 0 {
            return false;
        }
        let edge_is_boundary = shared == 1;
        // A boundary vertex moves only along its boundary, an interior one not onto it
        // along an edge of the boundary.
        if self.boundary[fu] != edge_is_boundary {
            return false;
        }
        let opposite = &opposite[..shared];
        // Link condition: the common neighbours are exactly the edge faces' third corners.
        // The neighbours are marked, not listed and sorted (that was a sixth of the run).
        if self.stamp == u32::MAX {
            self.near_to.fill(0);
            self.near_from.fill(0);
            self.stamp = 0;
        }
        self.stamp += 1;
        let s = self.stamp;
        let (mut nu, mut nv, mut common) = (0usize, 0usize, 0usize);
        for &f in &self.vf[self.vf_start[tu] as usize..self.vf_start[tu + 1] as usize] {
            for w in self.faces[f as usize] {
                if w != to && self.near_to[w as usize] != s {
                    self.near_to[w as usize] = s;
                    nv += 1;
                }
            }
        }
        for &f in &self.vf[self.vf_start[fu] as usize..self.vf_start[fu + 1] as usize] {
            for w in self.faces[f as usize] {
                if w != from && self.near_from[w as usize] != s {
                    self.near_from[w as usize] = s;
                    nu += 1;
                    if self.near_to[w as usize] == s {
                        if !opposite.contains(&w) {
                            return false;
                        }
                        common += 1;
                    }
                }
            }
        }
        if common != shared {
            return false;
        }
        // A triangle (or a tetrahedron's worth) would fold onto itself.
        if nu <= 2 || (nv <= 3 && !self.boundary[tu]) {
            return false;
        }
        // The faces that move: no flip, no sliver.
        let pt = self.pos[tu];
        for &f in self.fan(from) {
            let t = self.faces[f as usize];
            if t.contains(&to) {
                continue;
            }
            // (from, o0, o1) would become (to, o0, o1): refused where `to` already has
            // that face, which would then be there twice. The link condition does not
            // see it on some non-manifold meshes (a corrupt OBJ the fuzzer made).
            if shared == 2 && t.contains(&opposite[0]) && t.contains(&opposite[1]) {
                let (o0, o1) = (opposite[0], opposite[1]);
                if self.fan(to).iter().any(|&g| {
                    let u = self.faces[g as usize];
                    u.contains(&o0) && u.contains(&o1)
                }) {
                    return false;
                }
            }
            let p = t.map(|w| self.pos[w as usize]);
            let (_, n_old) = quality(p[0], p[1], p[2]);
            let moved = t.map(|w| if w == from { pt } else { self.pos[w as usize] });
            let (q_new, n_new) = quality(moved[0], moved[1], moved[2]);
            // A quality that overflowed or underflowed (coordinates near the ends of the
            // f64 range, as a corrupt binary file gives) is NaN or 0: refused, never let
            // through (the fuzzer found collapses onto such corners making faces of zero
            // area).
            if !q_new.is_finite() || q_new < min_quality {
                return false;
            }
            // Normal turned by more than 60 degrees (or not finite).
            let turn = dot(n_old, n_new) - 0.5 * norm(n_old) * norm(n_new);
            if turn.is_nan() || turn < 0.0 {
                return false;
            }
        }
        true
    }

    /// Removes `from`, its faces moving to `to` (the one or two on the edge die). Every
    /// corner of those faces is marked touched: they are the only vertices whose faces
    /// changed, so the fans of untouched vertices stay exact for the rest of the pass.
    fn collapse(&mut self, from: u32, to: u32) {
        let (a, b) = (
            self.vf_start[from as usize] as usize,
            self.vf_start[from as usize + 1] as usize,
        );
        for i in a..b {
            let f = self.vf[i] as usize;
            let t = &mut self.faces[f];
            for w in t.iter() {
                self.touched[*w as usize] = self.pass;
            }
            if t.contains(&to) {
                self.face_alive[f] = false;
            } else {
                for w in t.iter_mut() {
                    if *w == from {
                        *w = to;
                    }
                }
            }
        }
        self.alive[from as usize] = false;
        let q = self.quadric[from as usize];
        self.quadric[to as usize].add(&q);
    }

    /// Drops the removed vertices and the dead faces, keeping the order of both (so
    /// the result's vertices stay in input order), and rebuilds the fans.
    fn compact(&mut self) {
        let n = self.alive.len();
        let mut new_index = vec![u32::MAX; n];
        let mut m = 0usize;
        for (v, slot) in new_index.iter_mut().enumerate() {
            if self.alive[v] {
                *slot = m as u32;
                self.pos[m] = self.pos[v];
                self.orig[m] = self.orig[v];
                self.quadric[m] = self.quadric[v];
                self.boundary[m] = self.boundary[v];
                self.locked[m] = self.locked[v];
                m += 1;
            }
        }
        for a in [&mut self.alive, &mut self.boundary, &mut self.locked] {
            a.truncate(m);
        }
        self.alive.fill(true);
        self.pos.truncate(m);
        self.orig.truncate(m);
        self.quadric.truncate(m);
        self.touched.clear();
        self.touched.resize(m, 0);
        for marks in [&mut self.near_to, &mut self.near_from] {
            marks.clear();
            marks.resize(m, 0);
        }
        self.stamp = 0;
        let alive = &self.face_alive;
        let mut f = 0;
        self.faces.retain(|_| {
            f += 1;
            alive[f - 1]
        });
        for t in &mut self.faces {
            *t = t.map(|w| new_index[w as usize]);
        }
        self.build_fans();
    }
}

/// Simplifies `mesh` to at most `params.target_vertices` vertices where the rules above
/// allow (a mesh already at or below the target, or a target of 0, comes back
/// unchanged). See the module documentation.
///
/// The collapses run in passes (as in meshoptimizer's simplifier): each pass finds every
/// vertex's cheapest collapse, sorts them, and does them in cost order, skipping any
/// whose neighbourhood an earlier collapse of the same pass changed. A pass stops at a
/// cost of 1.5 times that of the candidate at rank half the collapses still needed
/// (once it has done a tenth of them, or all of them when they are fewer than 1/64 of
/// the vertices), so cheap collapses that later passes expose come before expensive
/// ones; where a vertex's cheapest collapse is refused, its next cheapest is taken only
/// below that cost. A pass reads the mesh in order and the next one runs on the
/// smaller mesh it leaves, where one global queue of collapses (the first version)
/// jumped about all of it: 88k vertices to 10k took 0.82 s that way, 0.32–0.37 s in
/// passes, with the same eigenvalue error (docs/measurements.md, "Dense frames").
pub fn simplify(mesh: &Mesh, params: &SimplifyParams) -> Simplified {
    let n = mesh.vertex_count();
    if !params.applies_to(n) {
        return Simplified {
            mesh: mesh.clone(),
            kept: (0..n as u32).collect(),
            collapses: 0,
        };
    }
    // One edge table and fan analysis for the boundary and the non-manifold elements.
    let (edges, fans) = super::topology::edges_and_fans(mesh);
    let mut boundary = vec![false; n];
    let mut locked: Vec<bool> = fans.count.iter().map(|&c| c > 1).collect();
    let mut boundary_edges = Vec::new();
    for (e, &c) in edges.edges.iter().zip(&edges.face_count) {
        let (a, b) = (e[0] as usize, e[1] as usize);
        if c == 1 {
            boundary[a] = true;
            boundary[b] = true;
            boundary_edges.push(*e);
        } else if c > 2 {
            locked[a] = true;
            locked[b] = true;
        }
    }
    let mut st = State {
        pos: mesh.positions.clone(),
        orig: (0..n as u32).collect(),
        faces: mesh.faces.clone(),
        face_alive: Vec::new(),
        vf_start: Vec::new(),
        vf: Vec::new(),
        alive: vec![true; n],
        boundary,
        locked,
        touched: vec![0; n],
        pass: 0,
        quadric: vec![Quadric::default(); n],
        self_cost: Vec::with_capacity(n),
        near_to: vec![0; n],
        near_from: vec![0; n],
        stamp: 0,
    };
    st.build_fans();
    for (t, p) in mesh
        .faces
        .iter()
        .map(|t| (t, t.map(|w| mesh.positions[w as usize])))
    {
        let normal = cross(sub(p[1], p[0]), sub(p[2], p[0]));
        // Weighted by the face's area.
        if let Some(q) = Quadric::through(p[0], normal, 0.5 * norm(normal)) {
            for &w in t {
                st.quadric[w as usize].add(&q);
            }
        }
    }
    // Boundary edges: a plane through the edge, perpendicular to its face.
    for b in boundary_edges {
        let (a, c) = (b[0] as usize, b[1] as usize);
        let Some(&f) = st
            .fan(b[0])
            .iter()
            .find(|&&f| mesh.faces[f as usize].contains(&b[1]))
        else {
            continue;
        };
        let p = mesh.faces[f as usize].map(|w| mesh.positions[w as usize]);
        let e = sub(mesh.positions[c], mesh.positions[a]);
        let perp = cross(e, cross(sub(p[1], p[0]), sub(p[2], p[0])));
        let w = params.boundary_weight * dot(e, e);
        if let Some(q) = Quadric::through(mesh.positions[a], perp, w) {
            st.quadric[a].add(&q);
            st.quadric[c].add(&q);
        }
    }
    let mut left = n;
    let mut collapses = 0;
    let mut candidates: Vec<Candidate> = Vec::with_capacity(n);
    let mut around: Vec<u32> = Vec::with_capacity(32);
    let mut options: Vec<Candidate> = Vec::with_capacity(32);
    // Whether a refused vertex's other collapses are held to the pass's goal from the
    // start (lifted for one pass when a pass does nothing).
    let mut capped = true;
    while left > params.target_vertices {
        st.pass += 1;
        st.update_self_costs();
        candidates.clear();
        for v in 0..st.alive.len() as u32 {
            if st.locked[v as usize] {
                continue;
            }
            // Straight from the faces: a neighbour seen twice gives the same candidate,
            // cheaper than sorting the neighbours out first.
            let q = st.quadric[v as usize];
            let mut best = Candidate {
                cost: f64::INFINITY,
                from: v,
                to: u32::MAX,
            };
            for &f in st.fan(v) {
                for w in st.faces[f as usize] {
                    if w != v {
                        let c = Candidate {
                            cost: st.cost(&q, w),
                            from: v,
                            to: w,
                        };
                        if c.order(&best) == Ordering::Less {
                            best = c;
                        }
                    }
                }
            }
            if best.to != u32::MAX {
                candidates.push(best);
            }
        }
        if candidates.is_empty() {
            break;
        }
        candidates.sort_unstable_by(Candidate::order);
        let need = left - params.target_vertices;
        let rank = need / 2;
        let cost_goal = if rank < candidates.len() {
            1.5 * candidates[rank].cost
        } else {
            f64::INFINITY
        };
        // The goal applies once a pass has done a tenth of what is needed, and the last
        // 1/64 of the mesh's vertices are done without it (one collapse each in many
        // passes over the whole mesh would cost more than their order could gain).
        let min_done = (need / 10).max(need.min(left / 64));
        let mut done = 0;
        for c in &candidates {
            if done == need {
                break;
            }
            if c.cost > cost_goal && done >= min_done {
                break;
            }
            if st.is_touched(c.from) {
                continue;
            }
            // The cheapest allowed collapse out of this vertex: mostly the candidate
            // itself (the cheapest of them all), else the next cheapest, if that is not
            // above the goal (it would jump ahead of cheaper candidates of other
            // vertices; a pass that finds nothing else lifts this cap).
            if !st.is_touched(c.to) && st.allowed(c.from, c.to, params.min_quality) {
                st.collapse(c.from, c.to);
                done += 1;
                continue;
            }
            st.neighbours_into(c.from, &mut around);
            let q = st.quadric[c.from as usize];
            options.clear();
            options.extend(around.iter().map(|&w| Candidate {
                cost: st.cost(&q, w),
                from: c.from,
                to: w,
            }));
            options.sort_unstable_by(Candidate::order);
            for o in &options[1..] {
                if o.cost > cost_goal && (capped || done >= min_done) {
                    break;
                }
                if !st.is_touched(o.to) && st.allowed(o.from, o.to, params.min_quality) {
                    st.collapse(o.from, o.to);
                    done += 1;
                    break;
                }
            }
        }
        if done == 0 && capped {
            capped = false;
            continue;
        }
        capped = true;
        if done == 0 {
            break;
        }
        left -= done;
        collapses += done;
        st.compact();
    }
    // The vertices left are in input order (compaction keeps it).
    let kept = st.orig;
    let faces = st.faces;
    let out = Mesh {
        positions: st.pos,
        faces,
        source_index: kept
            .iter()
            .map(|&v| mesh.source_index.get(v as usize).copied().unwrap_or(v))
            .collect(),
    };
    Simplified {
        mesh: out,
        kept,
        collapses,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{shapes, topology};

    /// Nothing for the loader's clean-up to drop: no face lost a corner or came twice,
    /// no vertex lost all its faces (the passes' stale fans would do the first two).
    fn assert_already_clean(m: &Mesh) {
        let (_, r) =
            crate::mesh::clean::clean(m.positions.clone(), m.faces.clone(), &Default::default());
        assert_eq!(
            (
                r.degenerate_faces_dropped,
                r.duplicate_faces_dropped,
                r.unreferenced_vertices_dropped
            ),
            (0, 0, 0)
        );
    }

    /// [`simplify`] with the default rules to `target` vertices.
    fn simplified_to(mesh: &Mesh, target: usize) -> Simplified {
        simplify(
            mesh,
            &SimplifyParams {
                target_vertices: target,
                ..Default::default()
            },
        )
    }

    fn euler(m: &Mesh) -> i64 {
        let e = topology::edges(m).edges.len() as i64;
        m.vertex_count() as i64 - e + m.face_count() as i64
    }

    #[test]
    fn sphere_keeps_topology_positions_and_area() {
        let s = shapes::icosphere(4);
        let out = simplified_to(&s, 500);
        let m = &out.mesh;
        assert_eq!(m.vertex_count(), 500);
        assert_eq!(out.collapses, s.vertex_count() - 500);
        assert_eq!(euler(m), 2);
        assert!(topology::boundary_edges(m).is_empty());
        assert!(topology::non_manifold_edges(m).is_empty());
        assert!(topology::non_manifold_vertices(m).is_empty());
        for (v, &src) in m.source_index.iter().enumerate() {
            assert_eq!(m.positions[v], s.positions[src as usize]);
        }
        let rel = (m.total_area() - s.total_area()).abs() / s.total_area();
        assert!(rel < 0.03, "area changed by {rel}");
        // No face lost a corner or came twice (the passes' stale fans would do that).
        assert_already_clean(m);
        // Every triangle keeps its orientation (outward on the sphere) and a sane shape.
        for f in 0..m.face_count() {
            let c = m.corners(f);
            let (q, n) = quality(c[0], c[1], c[2]);
            assert!(q >= 0.15, "face {f} quality {q}");
            assert!(dot(n, c[0]) > 0.0, "face {f} flipped");
        }
    }

    #[test]
    fn open_grid_keeps_its_outline() {
        let g = shapes::grid(40, 30);
        let loops_before = topology::boundary_loops(&g).len();
        let out = simplified_to(&g, 300);
        let m = &out.mesh;
        assert!(m.vertex_count() <= 300, "{}", m.vertex_count());
        assert_already_clean(m);
        assert_eq!(topology::boundary_loops(m).len(), loops_before);
        assert_eq!(euler(m), 1);
        // The outline's corners stay (the boundary only moves along itself).
        let xs: Vec<f64> = m.positions.iter().map(|p| p[0]).collect();
        let ys: Vec<f64> = m.positions.iter().map(|p| p[1]).collect();
        let bx = |v: &[f64]| {
            (
                v.iter().cloned().fold(f64::INFINITY, f64::min),
                v.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
            )
        };
        let gx: Vec<f64> = g.positions.iter().map(|p| p[0]).collect();
        let gy: Vec<f64> = g.positions.iter().map(|p| p[1]).collect();
        assert_eq!(bx(&xs), bx(&gx));
        assert_eq!(bx(&ys), bx(&gy));
        let rel = (m.total_area() - g.total_area()).abs() / g.total_area();
        assert!(rel < 1e-9, "a flat grid's area changed by {rel}");
    }

    /// A real open scan (a piece of james.obj: holes, several components, non-manifold
    /// vertices) at half its vertices: no new non-manifold element, the same holes.
    #[test]
    fn real_open_scan_keeps_its_holes() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/james_piece.obj");
        let scan = crate::mesh::io::load(&path).unwrap().mesh;
        let n = scan.vertex_count();
        let out = simplified_to(&scan, n / 2);
        let m = &out.mesh;
        assert_already_clean(m);
        assert!(
            m.vertex_count() <= n / 2 + n / 20,
            "{} of {n}",
            m.vertex_count()
        );
        assert_eq!(
            topology::boundary_loops(m).len(),
            topology::boundary_loops(&scan).len()
        );
        assert_eq!(topology::components(m).0, topology::components(&scan).0);
        assert!(topology::non_manifold_edges(m).len() <= topology::non_manifold_edges(&scan).len());
        assert!(
            topology::non_manifold_vertices(m).len()
                <= topology::non_manifold_vertices(&scan).len()
        );
        for (v, &k) in out.kept.iter().enumerate() {
            assert_eq!(m.positions[v], scan.positions[k as usize]);
            assert_eq!(m.source_index[v], scan.source_index[k as usize]);
        }
        let rel = (m.total_area() - scan.total_area()).abs() / scan.total_area();
        assert!(rel < 0.02, "area changed by {rel}");
    }

    #[test]
    fn deterministic_and_source_numbering_kept() {
        let mut s = shapes::icosphere(3);
        // A file numbering that is not the identity.
        s.source_index = (0..s.vertex_count() as u32).map(|i| 1000 + 3 * i).collect();
        let p = SimplifyParams {
            target_vertices: 200,
            ..Default::default()
        };
        let a = simplify(&s, &p);
        let b = simplify(&s, &p);
        assert_eq!(a.mesh, b.mesh);
        for (v, &k) in a.kept.iter().enumerate() {
            assert_eq!(a.mesh.source_index[v], 1000 + 3 * k);
        }
    }

    #[test]
    fn small_mesh_or_target_zero_unchanged() {
        let s = shapes::icosphere(3);
        for target in [0, 642, 5000] {
            let p = SimplifyParams {
                target_vertices: target,
                ..Default::default()
            };
            let out = simplify(&s, &p);
            assert_eq!(out.mesh, s);
            assert_eq!(out.collapses, 0);
        }
    }

    #[test]
    fn bad_parameters_are_named() {
        let bad = |p: SimplifyParams| p.check().unwrap_err().0;
        let d = SimplifyParams::default();
        assert!(d.check().is_ok());
        assert_eq!(
            bad(SimplifyParams {
                target_vertices: 10,
                ..d
            }),
            "target_vertices"
        );
        assert_eq!(
            bad(SimplifyParams {
                min_quality: 1.0,
                ..d
            }),
            "min_quality"
        );
        assert_eq!(
            bad(SimplifyParams {
                boundary_weight: f64::NAN,
                ..d
            }),
            "boundary_weight"
        );
    }
}
