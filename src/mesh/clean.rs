//! Clean-up of raw meshes as real scans need it, counted in a [`CleanReport`].
//!
//! In order: faces with a repeated corner ("degenerate") and faces of zero area are
//! dropped; faces with the same three corners as an earlier face (in either
//! orientation) are dropped; vertices no face uses are dropped; optionally components
//! smaller than [`CleanOptions::min_component_vertices`] are dropped (never all of them:
//! if every component is small the largest stays). Kept vertices keep their file order,
//! and [`Mesh::source_index`] maps each to its index in the file. Finally the topology
//! of the result (components, boundary, non-manifold edges and vertices; see
//! [`topology`](super::topology) for definitions) is measured, not changed.
//!
//! ```
//! use hkt_track::mesh::clean::{clean, CleanOptions};
//! let pos = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [9.0, 9.0, 9.0]];
//! let faces = vec![[0, 1, 2], [0, 2, 1], [1, 1, 2]];
//! let (mesh, report) = clean(pos, faces, &CleanOptions::default());
//! assert_eq!(mesh.face_count(), 1);
//! assert_eq!(report.duplicate_faces_dropped, 1);
//! assert_eq!(report.degenerate_faces_dropped, 1);
//! assert_eq!(report.unreferenced_vertices_dropped, 1);
//! assert_eq!(mesh.source_index, vec![0, 1, 2]);
//! ```

use super::topology::{component_labels, summary};
use super::Mesh;
use std::path::Path;

/// Settings for [`clean`].
#[derive(Clone, Debug)]
pub struct CleanOptions {
    /// Components with fewer vertices are dropped; 0 keeps all.
    pub min_component_vertices: usize,
    /// A face is zero-area when twice its area is at most this times its longest edge
    /// squared, i.e. its height is at most this fraction of its longest edge. The
    /// default 1e-12 catches exactly collinear and coincident corners after rounding,
    /// not merely thin faces (those are the operator's business).
    pub zero_area_tolerance: f64,
}

impl Default for CleanOptions {
    fn default() -> Self {
        Self {
            min_component_vertices: 0,
            zero_area_tolerance: 1e-12,
        }
    }
}

/// What clean-up found and did. Serialises to JSON for reports.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct CleanReport {
    /// Vertices handed to clean-up (for STL: after welding).
    pub input_vertices: usize,
    /// Triangles handed to clean-up (after fanning polygons).
    pub input_faces: usize,
    /// STL corners merged into an earlier corner with identical coordinates.
    pub welded_vertices: usize,
    /// Polygons with more than three corners that were fanned into triangles.
    pub polygons_triangulated: usize,
    /// Polygons with fewer than three corners, skipped by the parser.
    pub short_polygons_dropped: usize,
    /// Faces with a repeated corner index.
    pub degenerate_faces_dropped: usize,
    /// Faces with distinct corners but zero area (collinear or coincident positions).
    pub zero_area_faces_dropped: usize,
    /// Faces repeating the corners of an earlier face.
    pub duplicate_faces_dropped: usize,
    /// Vertices no (kept) face uses.
    pub unreferenced_vertices_dropped: usize,
    /// Components dropped for being smaller than the minimum size.
    pub small_components_dropped: usize,
    /// Vertices in those components.
    pub small_component_vertices_dropped: usize,
    /// Faces in those components.
    pub small_component_faces_dropped: usize,
    /// Vertices in the result.
    pub output_vertices: usize,
    /// Faces in the result.
    pub output_faces: usize,
    /// Connected components in the result.
    pub components: usize,
    /// Vertices per component in the result, largest first.
    pub component_sizes: Vec<usize>,
    /// Edges used by one face.
    pub boundary_edges: usize,
    /// Closed chains of boundary edges.
    pub boundary_loops: usize,
    /// Edges used by three or more faces.
    pub non_manifold_edges: usize,
    /// Vertices whose faces form more than one fan.
    pub non_manifold_vertices: usize,
    /// Two-face edges whose faces are oriented inconsistently.
    pub inconsistent_orientation_edges: usize,
}

impl CleanReport {
    /// Faces dropped for any reason.
    pub fn faces_dropped(&self) -> usize {
        self.degenerate_faces_dropped
            + self.zero_area_faces_dropped
            + self.duplicate_faces_dropped
            + self.small_component_faces_dropped
    }

    /// Vertices dropped for any reason (welding not included).
    pub fn vertices_dropped(&self) -> usize {
        self.unreferenced_vertices_dropped + self.small_component_vertices_dropped
    }

    /// Whether the result is one closed, manifold, consistently oriented surface.
    pub fn is_closed_manifold(&self) -> bool {
        self.boundary_edges == 0
            && self.non_manifold_edges == 0
            && self.non_manifold_vertices == 0
            && self.inconsistent_orientation_edges == 0
    }

    /// Logs the report in the given style ([`ReportLog`]): by default `info` for the
    /// summary, `warn` for anything dropped or non-manifold, so that no clean-up goes
    /// unseen.
    pub fn log_as(&self, path: &Path, style: ReportLog) {
        // tracing's levels are fixed per call site: one site per level, chosen here.
        macro_rules! at {
            ($quiet:expr, $loud:ident, $($field:tt)*) => {
                if $quiet {
                    tracing::debug!($($field)*)
                } else {
                    tracing::$loud!($($field)*)
                }
            };
        }
        let path = path.display();
        let stream = style == ReportLog::Stream;
        at!(
            stream,
            info,
            %path,
            vertices = self.output_vertices,
            faces = self.output_faces,
            components = self.components,
            boundary_loops = self.boundary_loops,
            boundary_edges = self.boundary_edges,
            "mesh loaded"
        );
        if self.welded_vertices > 0 || self.polygons_triangulated > 0 {
            at!(
                stream,
                info,
                %path,
                welded = self.welded_vertices,
                triangulated = self.polygons_triangulated,
                "mesh converted"
            );
        }
        // Dropped data is always worth a warning: the outputs lack those elements.
        if self.faces_dropped() > 0
            || self.vertices_dropped() > 0
            || self.short_polygons_dropped > 0
        {
            tracing::warn!(
                %path,
                degenerate = self.degenerate_faces_dropped,
                zero_area = self.zero_area_faces_dropped,
                duplicate = self.duplicate_faces_dropped,
                short_polygons = self.short_polygons_dropped,
                unreferenced_vertices = self.unreferenced_vertices_dropped,
                small_components = self.small_components_dropped,
                small_component_vertices = self.small_component_vertices_dropped,
                "mesh clean-up dropped elements"
            );
        }
        if self.non_manifold_edges > 0
            || self.non_manifold_vertices > 0
            || self.inconsistent_orientation_edges > 0
        {
            // Range scans triangulated from a depth image have a few non-manifold
            // vertices in nearly every frame (two pixel quads that meet at a corner
            // across a depth cut): in a stream, say it once.
            static SAID: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
            let said = stream && SAID.swap(true, std::sync::atomic::Ordering::Relaxed);
            // The note goes with the one warning, not with the debug lines after it.
            let note = if stream && !said {
                "; said once, later frames log it at debug level"
            } else {
                ""
            };
            at!(
                said,
                warn,
                %path,
                non_manifold_edges = self.non_manifold_edges,
                non_manifold_vertices = self.non_manifold_vertices,
                inconsistent_orientation_edges = self.inconsistent_orientation_edges,
                "mesh is not manifold (kept as is{note})"
            );
        }
    }
}

/// How a load reports its clean-up in the log ([`CleanReport::log_as`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ReportLog {
    /// One mesh given by hand: the summary at `info`, anything dropped or non-manifold
    /// at `warn`.
    #[default]
    Full,
    /// One frame of a capture stream, where the daemon's per-frame line already has the
    /// counts: the summary at `debug`, dropped elements still at `warn` every time, and
    /// non-manifold input at `warn` once per process, then at `debug`.
    Stream,
}

/// Cleans a mesh whose vertex `i` is vertex `i` of the file.
pub fn clean(
    positions: Vec<[f64; 3]>,
    faces: Vec<[u32; 3]>,
    opts: &CleanOptions,
) -> (Mesh, CleanReport) {
    let source = (0..positions.len() as u32).collect();
    clean_with_source(positions, faces, source, opts)
}

/// Cleans a mesh whose vertex `i` is vertex `source[i]` of the file (used after STL
/// welding). Faces must index into `positions` (out-of-range faces are dropped and
/// counted as degenerate rather than panicking).
pub fn clean_with_source(
    positions: Vec<[f64; 3]>,
    faces: Vec<[u32; 3]>,
    source: Vec<u32>,
    opts: &CleanOptions,
) -> (Mesh, CleanReport) {
    let n = positions.len();
    let mut r = CleanReport {
        input_vertices: n,
        input_faces: faces.len(),
        ..CleanReport::default()
    };
    let tol = opts.zero_area_tolerance;
    // 1. Degenerate and zero-area faces.
    let mut kept: Vec<[u32; 3]> = Vec::with_capacity(faces.len());
    for f in faces {
        let [a, b, c] = f;
        if a == b || b == c || a == c || f.iter().any(|&i| i as usize >= n) {
            r.degenerate_faces_dropped += 1;
            continue;
        }
        let (pa, pb, pc) = (
            positions[a as usize],
            positions[b as usize],
            positions[c as usize],
        );
        let (e0, e1, e2) = (super::sub(pb, pa), super::sub(pc, pa), super::sub(pc, pb));
        // Scale the edges to at most 1 so that the test is the same for a mesh in
        // metres or in light years and the squares below neither overflow nor underflow.
        let s = e0
            .iter()
            .chain(&e1)
            .chain(&e2)
            .fold(0.0f64, |m, x| m.max(x.abs()));
        if !(s > 0.0 && s.is_finite()) {
            r.zero_area_faces_dropped += 1;
            continue;
        }
        let inv = 1.0 / s;
        let (e0, e1, e2) = (
            super::scale(e0, inv),
            super::scale(e1, inv),
            super::scale(e2, inv),
        );
        let cr = super::cross(e0, e1);
        let lmax2 = super::dot(e0, e0)
            .max(super::dot(e1, e1))
            .max(super::dot(e2, e2));
        let cr2 = super::dot(cr, cr);
        // |cross| <= tol * lmax^2, squared; also catches all-coincident corners.
        // (Written so that a NaN tolerance also counts as zero area.)
        let area_ok = cr2 > tol * tol * lmax2 * lmax2;
        if !area_ok || lmax2 == 0.0 {
            r.zero_area_faces_dropped += 1;
            continue;
        }
        kept.push(f);
    }
    // 2. Duplicate faces (same corner set), keeping the first in file order. Faces are
    //    bucketed by their smallest corner (counting sort) and compared within buckets,
    //    which are tiny, instead of one global sort.
    let mut offsets = vec![0u32; n + 1];
    for f in &kept {
        offsets[*f.iter().min().unwrap_or(&0) as usize + 1] += 1;
    }
    for i in 0..n {
        offsets[i + 1] += offsets[i];
    }
    let mut fill = offsets.clone();
    let mut keys: Vec<(u64, u32)> = vec![(0, 0); kept.len()];
    for (fi, f) in kept.iter().enumerate() {
        let mut k = *f;
        k.sort_unstable();
        let slot = &mut fill[k[0] as usize];
        keys[*slot as usize] = (((k[1] as u64) << 32) | k[2] as u64, fi as u32);
        *slot += 1;
    }
    let mut dup = vec![false; kept.len()];
    for w in offsets.windows(2) {
        // Entries of a bucket are in face order, so the first of equal keys is the
        // earliest face.
        let b = &mut keys[w[0] as usize..w[1] as usize];
        if b.len() > 32 {
            // A hub vertex (e.g. the apex of a fanned polygon): sort instead of
            // comparing all pairs.
            b.sort_unstable();
            for j in 1..b.len() {
                if b[j].0 == b[j - 1].0 {
                    dup[b[j].1 as usize] = true;
                }
            }
            continue;
        }
        for j in 1..b.len() {
            if b[..j].iter().any(|e| e.0 == b[j].0) {
                dup[b[j].1 as usize] = true;
            }
        }
    }
    drop(keys);
    drop(fill);
    let before = kept.len();
    let mut i = 0;
    kept.retain(|_| {
        i += 1;
        !dup[i - 1]
    });
    r.duplicate_faces_dropped = before - kept.len();
    // 3. Unreferenced vertices.
    let mut used = vec![false; n];
    for f in &kept {
        for &v in f {
            used[v as usize] = true;
        }
    }
    r.unreferenced_vertices_dropped = used.iter().filter(|&&u| !u).count();
    // 4. Small components.
    if opts.min_component_vertices > 0 && !kept.is_empty() {
        let (count, label) = component_labels(n, &kept);
        let mut size = vec![0usize; count];
        for v in 0..n {
            if used[v] {
                size[label[v] as usize] += 1;
            }
        }
        let largest = (0..count)
            .max_by_key(|&c| (size[c], std::cmp::Reverse(c)))
            .unwrap_or(0);
        let drop_c: Vec<bool> = (0..count)
            .map(|c| size[c] > 0 && size[c] < opts.min_component_vertices && c != largest)
            .collect();
        r.small_components_dropped = drop_c.iter().filter(|&&d| d).count();
        if r.small_components_dropped > 0 {
            for v in 0..n {
                if used[v] && drop_c[label[v] as usize] {
                    used[v] = false;
                    r.small_component_vertices_dropped += 1;
                }
            }
            let before = kept.len();
            kept.retain(|f| used[f[0] as usize]);
            r.small_component_faces_dropped = before - kept.len();
        }
    }
    // 5. Compact, keeping file order.
    let mut remap = vec![u32::MAX; n];
    let mut out_pos = Vec::with_capacity(n - r.vertices_dropped());
    let mut out_src = Vec::with_capacity(n - r.vertices_dropped());
    for v in 0..n {
        if used[v] {
            remap[v] = out_pos.len() as u32;
            out_pos.push(positions[v]);
            out_src.push(source.get(v).copied().unwrap_or(v as u32));
        }
    }
    for f in &mut kept {
        *f = f.map(|v| remap[v as usize]);
    }
    let mesh = Mesh {
        positions: out_pos,
        faces: kept,
        source_index: out_src,
    };
    // 6. Measure.
    let s = summary(&mesh);
    r.output_vertices = mesh.vertex_count();
    r.output_faces = mesh.face_count();
    r.components = s.components;
    r.component_sizes = s.component_sizes;
    r.boundary_edges = s.boundary_edges;
    r.boundary_loops = s.boundary_loops;
    r.non_manifold_edges = s.non_manifold_edges;
    r.non_manifold_vertices = s.non_manifold_vertices;
    r.inconsistent_orientation_edges = s.inconsistent_orientation_edges;
    (mesh, r)
}
