//! Triangle meshes: the in-memory type every stage shares, plus loading and clean-up.
//!
//! A [`Mesh`] is an indexed triangle mesh in `f64`. It always carries
//! [`Mesh::source_index`], the vertex's index in the file it was read from, because
//! clean-up drops and welds vertices and every output of the program must name vertices
//! by their number in the input file.
//!
//! ```
//! use hkt_track::mesh::{shapes, Mesh};
//! let sphere: Mesh = shapes::icosphere(2);
//! assert_eq!(sphere.vertex_count(), 162);
//! // The inscribed polyhedron has slightly less area than the sphere (about 0.3 less).
//! assert!((sphere.total_area() - 4.0 * std::f64::consts::PI).abs() < 0.5);
//! ```

pub mod clean;
pub mod io;
pub mod mat3;
pub mod shapes;
pub mod simplify;
pub mod smooth;
pub mod topology;

/// An indexed triangle mesh.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions.
    pub positions: Vec<[f64; 3]>,
    /// Triangles as vertex indices into `positions`, counter-clockwise seen from outside.
    pub faces: Vec<[u32; 3]>,
    /// For each vertex, its index in the source file (identity for generated meshes).
    pub source_index: Vec<u32>,
}

impl Mesh {
    /// A mesh whose vertices are numbered as given (source index = position index).
    pub fn new(positions: Vec<[f64; 3]>, faces: Vec<[u32; 3]>) -> Self {
        let source_index = (0..positions.len() as u32).collect();
        Self {
            positions,
            faces,
            source_index,
        }
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Number of triangles.
    pub fn face_count(&self) -> usize {
        self.faces.len()
    }

    /// The three corner positions of face `f`.
    pub fn corners(&self, f: usize) -> [[f64; 3]; 3] {
        let [a, b, c] = self.faces[f];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }

    /// Area-weighted normal of face `f` (length = twice the area).
    pub fn face_normal_scaled(&self, f: usize) -> [f64; 3] {
        let [a, b, c] = self.corners(f);
        cross(sub(b, a), sub(c, a))
    }

    /// Area of face `f`.
    pub fn face_area(&self, f: usize) -> f64 {
        0.5 * norm(self.face_normal_scaled(f))
    }

    /// Total surface area.
    pub fn total_area(&self) -> f64 {
        (0..self.face_count()).map(|f| self.face_area(f)).sum()
    }

    /// Mean length over the three edges of every face (interior edges count twice,
    /// which is the usual convention and cheap).
    pub fn mean_edge_length(&self) -> f64 {
        if self.faces.is_empty() {
            return 0.0;
        }
        let mut sum = 0.0;
        for f in 0..self.face_count() {
            let [a, b, c] = self.corners(f);
            sum += dist(a, b) + dist(b, c) + dist(c, a);
        }
        sum / (3 * self.face_count()) as f64
    }

    /// Area-weighted vertex normals, unit length (zero for isolated vertices).
    pub fn vertex_normals(&self) -> Vec<[f64; 3]> {
        let mut n = vec![[0.0; 3]; self.vertex_count()];
        for f in 0..self.face_count() {
            let fnrm = self.face_normal_scaled(f);
            for &v in &self.faces[f] {
                n[v as usize] = add(n[v as usize], fnrm);
            }
        }
        for v in &mut n {
            let l = norm(*v);
            if l > 0.0 {
                *v = scale(*v, 1.0 / l);
            }
        }
        n
    }

    /// Axis-aligned bounding box `(min, max)`; `None` for an empty mesh.
    pub fn bounding_box(&self) -> Option<([f64; 3], [f64; 3])> {
        let first = *self.positions.first()?;
        let mut lo = first;
        let mut hi = first;
        for p in &self.positions {
            for i in 0..3 {
                lo[i] = lo[i].min(p[i]);
                hi[i] = hi[i].max(p[i]);
            }
        }
        Some((lo, hi))
    }
}

/// `a - b`.
#[inline]
pub fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `a + b`.
#[inline]
pub fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// `s * a`.
#[inline]
pub fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// Dot product.
#[inline]
pub fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Cross product.
#[inline]
pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Euclidean norm.
#[inline]
pub fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// Euclidean distance.
#[inline]
pub fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    norm(sub(a, b))
}
