//! Connectivity queries on a [`Mesh`]: vertex adjacency (CSR), connected components,
//! boundary edges, vertices and loops, and non-manifold edges and vertices.
//!
//! Definitions used throughout (and in [`CleanReport`](super::clean::CleanReport)):
//! - an edge is *boundary* when exactly one face uses it, *non-manifold* when three or
//!   more do;
//! - the faces around a vertex split into *fans*: two faces are in the same fan when they
//!   share an edge that ends at the vertex. A vertex is *non-manifold* when its faces form
//!   more than one fan (a pinch or bow-tie), however many faces each fan has;
//! - a *boundary loop* is a connected set of boundary edges, returned as one closed walk
//!   that uses each of its edges once. Where holes touch at a pinch vertex they form one
//!   loop that passes the vertex twice (the convention of `../shared/data/README.md`:
//!   james.obj has 552 boundary edges in 8 loops). The walk is built from the cycles that
//!   continue within the fan they arrived in, spliced at the shared vertices;
//! - components are edge-connected through faces; an isolated vertex is its own
//!   component.
//!
//! ```
//! use hkt_track::mesh::{shapes, topology};
//! let grid = shapes::grid(4, 3);
//! let loops = topology::boundary_loops(&grid);
//! assert_eq!(loops.len(), 1);
//! assert_eq!(topology::components(&grid).0, 1);
//! ```

use super::Mesh;

/// A compressed-sparse-row list: the items of row `i` are
/// `items[offsets[i] as usize..offsets[i + 1] as usize]`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Adjacency {
    /// Row starts, `rows + 1` entries.
    pub offsets: Vec<u32>,
    /// Row items (neighbour vertices, or incident faces for [`vertex_faces`]).
    pub neighbors: Vec<u32>,
}

impl Adjacency {
    /// The items of row `v`.
    #[inline]
    pub fn of(&self, v: usize) -> &[u32] {
        &self.neighbors[self.offsets[v] as usize..self.offsets[v + 1] as usize]
    }

    /// Number of items in row `v`.
    #[inline]
    pub fn degree(&self, v: usize) -> usize {
        (self.offsets[v + 1] - self.offsets[v]) as usize
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Builds a CSR from `(row, item)` pairs given by a callback, rows `0..rows`.
fn csr(rows: usize, mut each: impl FnMut(&mut dyn FnMut(u32, u32))) -> Adjacency {
    let mut offsets = vec![0u32; rows + 1];
    each(&mut |r, _| offsets[r as usize + 1] += 1);
    for i in 0..rows {
        offsets[i + 1] += offsets[i];
    }
    let mut fill = offsets.clone();
    let mut neighbors = vec![0u32; offsets[rows] as usize];
    each(&mut |r, x| {
        let slot = &mut fill[r as usize];
        neighbors[*slot as usize] = x;
        *slot += 1;
    });
    Adjacency { offsets, neighbors }
}

/// For every vertex, its neighbours (sorted, no repeats).
pub fn vertex_neighbors(mesh: &Mesh) -> Adjacency {
    let n = mesh.vertex_count();
    let raw = csr(n, |emit| {
        for f in &mesh.faces {
            for k in 0..3 {
                emit(f[k], f[(k + 1) % 3]);
                emit(f[k], f[(k + 2) % 3]);
            }
        }
    });
    // Sort and dedup each row, compacting in place.
    let mut offsets = Vec::with_capacity(n + 1);
    let mut neighbors = raw.neighbors.clone();
    let mut out = 0usize;
    offsets.push(0u32);
    for v in 0..n {
        let (s, e) = (raw.offsets[v] as usize, raw.offsets[v + 1] as usize);
        let row = &mut neighbors[s..e];
        row.sort_unstable();
        let mut last = u32::MAX;
        for i in s..e {
            let x = neighbors[i];
            if x != last && x as usize != v {
                neighbors[out] = x;
                out += 1;
                last = x;
            }
        }
        offsets.push(out as u32);
    }
    neighbors.truncate(out);
    Adjacency { offsets, neighbors }
}

/// For every vertex, the faces that use it (in face order).
pub fn vertex_faces(mesh: &Mesh) -> Adjacency {
    csr(mesh.vertex_count(), |emit| {
        for (fi, f) in mesh.faces.iter().enumerate() {
            for &v in f {
                emit(v, fi as u32);
            }
        }
    })
}

/// Union-find with path halving.
pub(crate) struct UnionFind(Vec<u32>);

impl UnionFind {
    pub fn new(n: usize) -> Self {
        Self((0..n as u32).collect())
    }
    #[inline]
    pub fn find(&mut self, mut x: u32) -> u32 {
        while self.0[x as usize] != x {
            let p = self.0[self.0[x as usize] as usize];
            self.0[x as usize] = p;
            x = p;
        }
        x
    }
    #[inline]
    pub fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            // Smaller root wins: deterministic and keeps labels in vertex order.
            let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
            self.0[hi as usize] = lo;
        }
    }

    /// `(count, label per element)`: the sets numbered `0..count` in order of their
    /// lowest element (the smaller root always wins, so a root is its set's lowest
    /// element and is labelled before the rest of its set).
    pub fn labels(&mut self) -> (usize, Vec<u32>) {
        let n = self.0.len();
        let mut label = vec![u32::MAX; n];
        let mut count = 0u32;
        for v in 0..n {
            let r = self.find(v as u32) as usize;
            if label[r] == u32::MAX {
                label[r] = count;
                count += 1;
            }
            label[v] = label[r];
        }
        (count as usize, label)
    }
}

/// Connected components: `(count, label per vertex)`, labels `0..count` numbered in
/// order of each component's lowest vertex. Isolated vertices are components of their own.
pub fn components(mesh: &Mesh) -> (usize, Vec<u32>) {
    component_labels(mesh.vertex_count(), &mesh.faces)
}

pub(crate) fn component_labels(n: usize, faces: &[[u32; 3]]) -> (usize, Vec<u32>) {
    let mut uf = UnionFind::new(n);
    for f in faces {
        uf.union(f[0], f[1]);
        uf.union(f[1], f[2]);
    }
    uf.labels()
}

/// Every undirected edge once, with how many faces use it.
#[derive(Clone, Debug, Default)]
pub struct Edges {
    /// Edge endpoints, smaller index first, sorted.
    pub edges: Vec<[u32; 2]>,
    /// Faces using each edge.
    pub face_count: Vec<u32>,
    /// For boundary edges (one face): that face; otherwise `u32::MAX`.
    pub boundary_face: Vec<u32>,
    /// Two-face edges that both faces traverse in the same direction (the faces are
    /// oriented inconsistently across the edge).
    pub inconsistent_orientation: usize,
}

/// Sorts each bucket of a bucketed list in place (insertion sort: buckets are vertex
/// stars, a handful of entries each; large ones fall back to the library sort).
fn sort_buckets(offsets: &[u32], items: &mut [u64]) {
    for w in offsets.windows(2) {
        let b = &mut items[w[0] as usize..w[1] as usize];
        if b.len() > 24 {
            b.sort_unstable();
            continue;
        }
        for i in 1..b.len() {
            let x = b[i];
            let mut j = i;
            while j > 0 && b[j - 1] > x {
                b[j] = b[j - 1];
                j -= 1;
            }
            b[j] = x;
        }
    }
}

/// The edge table of a mesh. The 3F directed edges are bucketed by their smaller
/// endpoint (a counting sort) and each small bucket sorted by the larger endpoint,
/// which is several times faster than one global sort.
pub fn edges(mesh: &Mesh) -> Edges {
    build_edges(mesh, None)
}

/// The corner of face `f` at vertex `v` (`3 f + k`).
#[inline]
fn corner(faces: &[[u32; 3]], f: u32, v: u32) -> u32 {
    let t = faces[f as usize];
    let k = if t[0] == v {
        0
    } else if t[1] == v {
        1
    } else {
        2
    };
    3 * f + k
}

/// Builds the edge table; with `corners`, also joins the corners (face, vertex) of
/// faces that share an edge, at both of its endpoints, which is what makes two faces
/// part of the same fan.
fn build_edges(mesh: &Mesh, mut corners: Option<&mut UnionFind>) -> Edges {
    let n = mesh.vertex_count();
    // Entry: larger endpoint << 32 | face << 3 | forward << 2 | k, for the edge from
    // corner k to corner k + 1 of the face; "forward" = it runs from the smaller
    // endpoint to the larger. Faces beyond 2^29 would not fit (a 6 GB mesh).
    debug_assert!(mesh.face_count() < 1 << 29);
    let he = csr64(n, |emit| {
        for (fi, f) in mesh.faces.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (f[k], f[(k + 1) % 3]);
                let fwd = a < b;
                let (lo, hi) = if fwd { (a, b) } else { (b, a) };
                emit(
                    lo,
                    ((hi as u64) << 32) | ((fi as u64) << 3) | ((fwd as u64) << 2) | k as u64,
                );
            }
        }
    });
    let (offsets, mut items) = he;
    sort_buckets(&offsets, &mut items);
    let mut out = Edges {
        edges: Vec::with_capacity(items.len() / 2 + 16),
        face_count: Vec::with_capacity(items.len() / 2 + 16),
        boundary_face: Vec::with_capacity(items.len() / 2 + 16),
        inconsistent_orientation: 0,
    };
    let face_of = |x: u64| (x as u32) >> 3;
    // Corners (3 face + local index) of the smaller and larger endpoint.
    let corners_of = |x: u64| {
        let (f, k, fwd) = ((x as u32) >> 3, (x as u32) & 3, x & 4 != 0);
        let (c0, c1) = (3 * f + k, 3 * f + (k + 1) % 3);
        if fwd {
            (c0, c1)
        } else {
            (c1, c0)
        }
    };
    for lo in 0..n {
        let b = &items[offsets[lo] as usize..offsets[lo + 1] as usize];
        let mut i = 0;
        while i < b.len() {
            let hi = b[i] >> 32;
            let mut j = i + 1;
            while j < b.len() && b[j] >> 32 == hi {
                j += 1;
            }
            let c = (j - i) as u32;
            out.edges.push([lo as u32, hi as u32]);
            out.face_count.push(c);
            out.boundary_face
                .push(if c == 1 { face_of(b[i]) } else { u32::MAX });
            if c == 2 && (b[i] & 4) == (b[i + 1] & 4) {
                out.inconsistent_orientation += 1;
            }
            if let Some(uf) = corners.as_deref_mut() {
                let (l0, h0) = corners_of(b[i]);
                for e in &b[i + 1..j] {
                    let (l, h) = corners_of(*e);
                    uf.union(l0, l);
                    uf.union(h0, h);
                }
            }
            i = j;
        }
    }
    out
}

/// Like [`csr`] for `u64` items: `(offsets, items)`.
fn csr64(rows: usize, mut each: impl FnMut(&mut dyn FnMut(u32, u64))) -> (Vec<u32>, Vec<u64>) {
    let mut offsets = vec![0u32; rows + 1];
    each(&mut |r, _| offsets[r as usize + 1] += 1);
    for i in 0..rows {
        offsets[i + 1] += offsets[i];
    }
    let mut fill = offsets.clone();
    let mut items = vec![0u64; offsets[rows] as usize];
    each(&mut |r, x| {
        let slot = &mut fill[r as usize];
        items[*slot as usize] = x;
        *slot += 1;
    });
    (offsets, items)
}

/// Edges used by exactly one face.
pub fn boundary_edges(mesh: &Mesh) -> Vec<[u32; 2]> {
    let e = edges(mesh);
    e.edges
        .iter()
        .zip(&e.face_count)
        .filter(|(_, &c)| c == 1)
        .map(|(e, _)| *e)
        .collect()
}

/// Whether each vertex lies on a boundary edge.
pub fn boundary_vertices(mesh: &Mesh) -> Vec<bool> {
    let mut b = vec![false; mesh.vertex_count()];
    for [x, y] in boundary_edges(mesh) {
        b[x as usize] = true;
        b[y as usize] = true;
    }
    b
}

/// Edges used by three or more faces.
pub fn non_manifold_edges(mesh: &Mesh) -> Vec<[u32; 2]> {
    let e = edges(mesh);
    e.edges
        .iter()
        .zip(&e.face_count)
        .filter(|(_, &c)| c > 2)
        .map(|(e, _)| *e)
        .collect()
}

/// Fan structure: for every corner (`3 * face + k`), a representative corner of its fan
/// (equal for corners in the same fan), and the number of fans per vertex.
pub(crate) struct Fans {
    root: Vec<u32>,
    pub count: Vec<u32>,
}

/// The edge table and the fans in one pass (a union-find over the 3F corners, joined
/// across every edge while the table is built).
pub(crate) fn edges_and_fans(mesh: &Mesh) -> (Edges, Fans) {
    let mut uf = UnionFind::new(3 * mesh.face_count());
    let e = build_edges(mesh, Some(&mut uf));
    let mut count = vec![0u32; mesh.vertex_count()];
    let mut root = Vec::with_capacity(3 * mesh.face_count());
    for (c, &v) in mesh.faces.iter().flatten().enumerate() {
        let r = uf.find(c as u32);
        if r as usize == c {
            count[v as usize] += 1;
        }
        root.push(r);
    }
    (e, Fans { root, count })
}

pub(crate) fn fans(mesh: &Mesh) -> Fans {
    edges_and_fans(mesh).1
}

impl Fans {
    /// The fan (a representative corner) of face `f` at vertex `v`.
    fn of(&self, faces: &[[u32; 3]], v: usize, f: u32) -> u32 {
        self.root[corner(faces, f, v as u32) as usize]
    }
}

/// Vertices whose faces form more than one fan (pinch / bow-tie vertices), ascending.
pub fn non_manifold_vertices(mesh: &Mesh) -> Vec<u32> {
    let f = fans(mesh);
    (0..mesh.vertex_count() as u32)
        .filter(|&v| f.count[v as usize] > 1)
        .collect()
}

/// Boundary loops as closed vertex walks (the closing edge back to the first vertex is
/// implied); every boundary edge lies on exactly one loop, once. A pinch vertex where two
/// holes touch appears twice in its loop. Loops come in order of their first edge.
/// Where edges with more than two faces cut the boundary into open chains, a loop is a
/// vertex-connected group of such chains, each with both its ends, and no closing edge
/// is implied; the count is then that of the boundary's connected pieces, which edge
/// collapses along the boundary do not change.
pub fn boundary_loops(mesh: &Mesh) -> Vec<Vec<u32>> {
    let (e, f) = edges_and_fans(mesh);
    boundary_loops_from(mesh, &e, &f)
}

pub(crate) fn boundary_loops_from(mesh: &Mesh, e: &Edges, fans: &Fans) -> Vec<Vec<u32>> {
    let cycles = boundary_cycles(mesh, e, fans);
    if cycles.len() < 2 {
        return cycles;
    }
    // Group cycles that share a vertex, then splice each group into one walk.
    let mut uf = UnionFind::new(cycles.len());
    let mut owner = vec![u32::MAX; mesh.vertex_count()];
    for (ci, c) in cycles.iter().enumerate() {
        for &v in c {
            let o = owner[v as usize];
            if o == u32::MAX {
                owner[v as usize] = ci as u32;
            } else {
                uf.union(o, ci as u32);
            }
        }
    }
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut group_of = vec![usize::MAX; cycles.len()];
    for ci in 0..cycles.len() {
        let r = uf.find(ci as u32) as usize;
        if group_of[r] == usize::MAX {
            group_of[r] = groups.len();
            groups.push(Vec::new());
        }
        groups[group_of[r]].push(ci);
    }
    let mut cycles: Vec<Option<Vec<u32>>> = cycles.into_iter().map(Some).collect();
    let mut out = Vec::with_capacity(groups.len());
    for g in groups {
        let mut walk = cycles[g[0]].take().unwrap_or_default();
        let mut rest: Vec<Vec<u32>> = g[1..].iter().filter_map(|&c| cycles[c].take()).collect();
        // Each pass splices every remaining cycle that touches the walk; a group is
        // vertex-connected, so every pass makes progress.
        while !rest.is_empty() {
            let before = rest.len();
            let mut i = 0;
            while i < rest.len() {
                let c = &rest[i];
                let hit = c
                    .iter()
                    .enumerate()
                    .find_map(|(k, v)| walk.iter().position(|w| w == v).map(|p| (k, p)));
                if let Some((k, p)) = hit {
                    let c = rest.swap_remove(i);
                    // walk[..=p] + c rotated to start at c[k], back to walk[p], + walk[p+1..]
                    let mut spliced = Vec::with_capacity(walk.len() + c.len());
                    spliced.extend_from_slice(&walk[..=p]);
                    spliced.extend(c[k + 1..].iter().chain(&c[..k]));
                    spliced.push(walk[p]);
                    spliced.extend_from_slice(&walk[p + 1..]);
                    walk = spliced;
                } else {
                    i += 1;
                }
            }
            if rest.len() == before {
                // Cannot happen for a connected group; keep the cycles rather than loop.
                out.append(&mut rest);
            }
        }
        out.push(walk);
    }
    out
}

/// Boundary cycles that continue within the fan they arrived in at every vertex, so each
/// passes a vertex at most once.
fn boundary_cycles(mesh: &Mesh, e: &Edges, fans: &Fans) -> Vec<Vec<u32>> {
    let bidx: Vec<usize> = (0..e.edges.len())
        .filter(|&i| e.face_count[i] == 1)
        .collect();
    if bidx.is_empty() {
        return Vec::new();
    }
    // Boundary edges incident to each vertex.
    let at = csr(mesh.vertex_count(), |emit| {
        for (j, &i) in bidx.iter().enumerate() {
            emit(e.edges[i][0], j as u32);
            emit(e.edges[i][1], j as u32);
        }
    });
    let mut used = vec![false; bidx.len()];
    let mut loops = Vec::new();
    for start in 0..bidx.len() {
        if used[start] {
            continue;
        }
        used[start] = true;
        let [a, b] = e.edges[bidx[start]];
        let mut lp = vec![a];
        let (mut cur_e, mut v) = (start, b);
        loop {
            let face = e.boundary_face[bidx[cur_e]];
            let fan = fans.of(&mesh.faces, v as usize, face);
            let mut same_fan_seen = false;
            let mut next = None;
            let mut fallback = None;
            for &j in at.of(v as usize) {
                let j = j as usize;
                if j == cur_e {
                    continue;
                }
                let jf = e.boundary_face[bidx[j]];
                if fans.of(&mesh.faces, v as usize, jf) == fan {
                    same_fan_seen = true;
                    if !used[j] {
                        next = Some(j);
                        break;
                    }
                } else if !used[j] && fallback.is_none() {
                    fallback = Some(j);
                }
            }
            let next = match (next, same_fan_seen) {
                (Some(j), _) => j,
                (None, false) => match fallback {
                    Some(j) => j,
                    None => break,
                },
                (None, true) => break, // back at the start edge (or a used one): closed
            };
            used[next] = true;
            lp.push(v);
            let [x, y] = e.edges[bidx[next]];
            v = if x == v { y } else { x };
            cur_e = next;
        }
        // An open walk (it stopped at a non-manifold edge's corner, with no boundary
        // edge left to go on) keeps its last vertex. Without it, which loop an open
        // chain was grouped with depended on the direction it was walked in, and a
        // simplification that shortened the chain could change the count (the fuzzer's
        // case in tests/suite/mesh_fuzz.rs).
        if v != lp[0] {
            lp.push(v);
        }
        loops.push(lp);
    }
    loops
}

/// Topology numbers of a mesh in one pass, as [`CleanReport`](super::clean::CleanReport)
/// states them.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Summary {
    /// Connected components.
    pub components: usize,
    /// Vertices per component, largest first.
    pub component_sizes: Vec<usize>,
    /// Edges with one face.
    pub boundary_edges: usize,
    /// Boundary loops.
    pub boundary_loops: usize,
    /// Edges with three or more faces.
    pub non_manifold_edges: usize,
    /// Vertices with more than one fan.
    pub non_manifold_vertices: usize,
    /// Two-face edges whose faces disagree in orientation.
    pub inconsistent_orientation_edges: usize,
}

/// Computes the [`Summary`] of a mesh.
pub fn summary(mesh: &Mesh) -> Summary {
    let (e, f) = edges_and_fans(mesh);
    let loops = boundary_loops_from(mesh, &e, &f);
    let (count, labels) = components(mesh);
    let mut sizes = vec![0usize; count];
    for &l in &labels {
        sizes[l as usize] += 1;
    }
    sizes.sort_unstable_by(|a, b| b.cmp(a));
    Summary {
        components: count,
        component_sizes: sizes,
        boundary_edges: e.face_count.iter().filter(|&&c| c == 1).count(),
        boundary_loops: loops.len(),
        non_manifold_edges: e.face_count.iter().filter(|&&c| c > 2).count(),
        non_manifold_vertices: f.count.iter().filter(|&&c| c > 1).count(),
        inconsistent_orientation_edges: e.inconsistent_orientation,
    }
}
