//! Reading and writing triangle meshes: PLY, OBJ, OFF and STL.
//!
//! [`load`] reads a file, parses it into a polygon soup with the file's own vertex
//! numbering, triangulates polygons by fanning from their first corner (a choice that
//! depends on connectivity only, so frames with the same polygon connectivity get the
//! same triangles), and runs [`clean`](super::clean::clean) on the result. Everything
//! clean-up did is counted in the [`CleanReport`] and logged; nothing is dropped silently.
//!
//! Bad input is a [`MeshError`] that names the file and the place (line or byte offset)
//! and what is wrong; no input makes the loader panic, and header counts are checked
//! against the file size and [`LoadOptions`] limits before anything is allocated.
//!
//! The format comes from the extension (`.ply`, `.obj`, `.off`, `.stl`, any case); a file
//! with another extension is sniffed from its first bytes.
//!
//! ```
//! use hkt_track::mesh::io::{load_bytes, LoadOptions};
//! let obj = b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";
//! let loaded = load_bytes(obj, "quad.obj".as_ref(), &LoadOptions::default()).unwrap();
//! assert_eq!(loaded.mesh.face_count(), 2); // the quad, fanned
//! assert_eq!(loaded.report.boundary_loops, 1);
//! ```

mod obj;
mod off;
mod ply;
mod stl;
pub(crate) mod text;

pub use self::obj::save_obj;
pub use self::ply::save_ply;
pub use super::clean::{CleanReport, ReportLog};

use super::clean::{clean_with_source, CleanOptions};
use super::Mesh;
use std::fmt;
use std::path::{Path, PathBuf};

/// Mesh file formats the loader understands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Format {
    /// Stanford PLY, ASCII or binary of either endianness.
    Ply,
    /// Wavefront OBJ.
    Obj,
    /// Object File Format and its COFF/NOFF/STOFF/4OFF variants (ASCII).
    Off,
    /// STL, ASCII or binary.
    Stl,
}

impl Format {
    /// The format an extension names (case-insensitive), if any.
    pub fn from_extension(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "ply" => Some(Format::Ply),
            "obj" => Some(Format::Obj),
            "off" | "coff" | "noff" => Some(Format::Off),
            "stl" => Some(Format::Stl),
            _ => None,
        }
    }

    /// The format a file's content unmistakably declares: PLY's `ply` magic line, an
    /// OFF keyword as the first token, a binary STL whose size matches its triangle
    /// count, or an ASCII STL (`solid` ... `facet`). `None` for OBJ and anything else.
    pub fn signature(bytes: &[u8]) -> Option<Format> {
        let head = &bytes[..bytes.len().min(512)];
        let first_line = text::Lines::new(head).next().map_or(&b""[..], |l| l.bytes);
        let mut t = text::tokens(first_line);
        let first = t.next().unwrap_or(b"");
        if first == b"ply" && t.next().is_none() {
            return Some(Format::Ply);
        }
        if off::is_off_keyword(first) {
            return Some(Format::Off);
        }
        if stl::looks_binary(bytes) || stl::looks_ascii(bytes) {
            return Some(Format::Stl);
        }
        None
    }

    /// Guesses the format from the first bytes of a file.
    pub fn sniff(bytes: &[u8]) -> Option<Format> {
        let head = &bytes[..bytes.len().min(512)];
        let trimmed = trim_start(head);
        if trimmed.starts_with(b"ply") {
            return Some(Format::Ply);
        }
        if trimmed.starts_with(b"solid") || stl::looks_binary(bytes) {
            return Some(Format::Stl);
        }
        // OFF: first token ends in "OFF" ([ST][C][N][4][n]OFF).
        let first = text::tokens(trimmed).next().unwrap_or(b"");
        if off::is_off_keyword(first) {
            return Some(Format::Off);
        }
        // OBJ: some line starts with a known statement.
        for line in text::Lines::new(head) {
            let mut t = text::tokens(line.bytes);
            if let Some(k) = t.next() {
                if matches!(
                    k,
                    b"v" | b"vt" | b"vn" | b"f" | b"o" | b"g" | b"mtllib" | b"usemtl"
                ) {
                    return Some(Format::Obj);
                }
            }
        }
        None
    }
}

fn trim_start(b: &[u8]) -> &[u8] {
    let i = b
        .iter()
        .position(|c| !c.is_ascii_whitespace())
        .unwrap_or(b.len());
    &b[i..]
}

/// Limits and clean-up settings for [`load_with`].
#[derive(Clone, Debug)]
pub struct LoadOptions {
    /// Largest vertex count accepted (file vertices; for STL, distinct corners).
    pub max_vertices: usize,
    /// Largest face count accepted (polygons in the file, and triangles after fanning).
    pub max_faces: usize,
    /// Connected components with fewer vertices are dropped (and reported). 0 keeps all.
    pub min_component_vertices: usize,
    /// A face counts as zero-area when its height is at most this fraction of its
    /// longest edge (see [`CleanOptions::zero_area_tolerance`]).
    pub zero_area_tolerance: f64,
    /// Force a format instead of going by extension and content.
    pub format: Option<Format>,
    /// How the clean-up report is logged (frames of a stream: quietly).
    pub report_log: ReportLog,
}

impl Default for LoadOptions {
    fn default() -> Self {
        Self {
            max_vertices: 5_000_000,
            max_faces: 10_000_000,
            min_component_vertices: 0,
            zero_area_tolerance: CleanOptions::default().zero_area_tolerance,
            format: None,
            report_log: ReportLog::Full,
        }
    }
}

impl LoadOptions {
    /// The clean-up part of these options.
    pub fn clean_options(&self) -> CleanOptions {
        CleanOptions {
            min_component_vertices: self.min_component_vertices,
            zero_area_tolerance: self.zero_area_tolerance,
        }
    }
}

/// A loaded, cleaned mesh with what clean-up did.
#[derive(Clone, Debug)]
pub struct LoadedMesh {
    /// The cleaned mesh; `source_index` maps its vertices to the file's numbering.
    pub mesh: Mesh,
    /// What clean-up found and did.
    pub report: CleanReport,
    /// Vertices in the file (for STL: triangle corners, before welding).
    pub file_vertices: usize,
    /// Faces (polygons) in the file.
    pub file_faces: usize,
    /// The format that was read.
    pub format: Format,
}

/// Where in a file something went wrong.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Place {
    /// The file as a whole (e.g. its size).
    File,
    /// A 1-based line number (text formats).
    Line(usize),
    /// A 0-based byte offset (binary formats).
    Byte(u64),
}

impl fmt::Display for Place {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Place::File => write!(f, "whole file"),
            Place::Line(l) => write!(f, "line {l}"),
            Place::Byte(b) => write!(f, "byte {b}"),
        }
    }
}

/// Everything that can go wrong reading or writing a mesh. Every variant names the file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MeshError {
    /// The operating system refused a read or write.
    #[error("{}: {op}: {source}", .path.display())]
    Io {
        path: PathBuf,
        op: &'static str,
        #[source]
        source: std::io::Error,
    },
    /// Neither the extension nor the content names a supported format, or the file uses
    /// a feature the loader does not implement.
    #[error("{}: unsupported: {what}", .path.display())]
    Unsupported { path: PathBuf, what: String },
    /// The file holds no faces (or none survive clean-up).
    #[error("{}: no faces: {what}", .path.display())]
    Empty { path: PathBuf, what: String },
    /// Syntax the format does not allow.
    #[error("{}: {place}: {what}", .path.display())]
    Malformed {
        path: PathBuf,
        place: Place,
        what: String,
    },
    /// A NaN or infinite coordinate.
    #[error("{}: {place}: vertex {vertex} has a non-finite coordinate ({value})", .path.display())]
    NonFinite {
        path: PathBuf,
        place: Place,
        vertex: usize,
        value: f64,
    },
    /// A face names a vertex that does not exist.
    #[error("{}: {place}: face {face} refers to vertex {index} (0-based), but the file has {vertex_count} vertices", .path.display())]
    IndexOutOfRange {
        path: PathBuf,
        place: Place,
        face: usize,
        index: i64,
        vertex_count: usize,
    },
    /// The file ends before the data its header or syntax promises.
    #[error("{}: {place}: file ends early: {what}", .path.display())]
    Truncated {
        path: PathBuf,
        place: Place,
        what: String,
    },
    /// A header count that the file cannot possibly hold.
    #[error("{}: {place}: header declares {count} {element}, {why}", .path.display())]
    AbsurdCount {
        path: PathBuf,
        place: Place,
        element: String,
        count: u64,
        why: String,
    },
    /// More vertices or faces than [`LoadOptions`] allows.
    #[error("{}: {place}: {count} {what} exceed the limit of {limit} (LoadOptions)", .path.display())]
    TooLarge {
        path: PathBuf,
        place: Place,
        what: &'static str,
        count: u64,
        limit: u64,
    },
    /// A caller passed inconsistent data to a writer.
    #[error("{}: {what}", .path.display())]
    InvalidArgument { path: PathBuf, what: String },
}

impl MeshError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            MeshError::Io { path, .. }
            | MeshError::Unsupported { path, .. }
            | MeshError::Empty { path, .. }
            | MeshError::Malformed { path, .. }
            | MeshError::NonFinite { path, .. }
            | MeshError::IndexOutOfRange { path, .. }
            | MeshError::Truncated { path, .. }
            | MeshError::AbsurdCount { path, .. }
            | MeshError::TooLarge { path, .. }
            | MeshError::InvalidArgument { path, .. } => path,
        }
    }

    /// The place in the file, where the error has one.
    pub fn place(&self) -> Option<Place> {
        match self {
            MeshError::Malformed { place, .. }
            | MeshError::NonFinite { place, .. }
            | MeshError::IndexOutOfRange { place, .. }
            | MeshError::Truncated { place, .. }
            | MeshError::AbsurdCount { place, .. }
            | MeshError::TooLarge { place, .. } => Some(*place),
            _ => None,
        }
    }
}

/// A parsed file before clean-up: file-numbered vertices and fanned triangles.
#[derive(Debug, Default)]
pub(crate) struct RawMesh {
    pub positions: Vec<[f64; 3]>,
    pub faces: Vec<[u32; 3]>,
    /// File vertex for each position (only STL, whose corners are welded).
    pub source_index: Option<Vec<u32>>,
    pub file_vertices: usize,
    pub file_faces: usize,
    pub polygons_triangulated: usize,
    pub short_polygons: usize,
    pub welded_vertices: usize,
}

/// Parser context: the file (for errors) and the limits.
pub(crate) struct Ctx<'a> {
    pub path: &'a Path,
    pub opts: &'a LoadOptions,
}

impl Ctx<'_> {
    pub fn p(&self) -> PathBuf {
        self.path.to_path_buf()
    }

    pub fn malformed(&self, place: Place, what: impl Into<String>) -> MeshError {
        MeshError::Malformed {
            path: self.p(),
            place,
            what: what.into(),
        }
    }

    pub fn truncated(&self, place: Place, what: impl Into<String>) -> MeshError {
        MeshError::Truncated {
            path: self.p(),
            place,
            what: what.into(),
        }
    }

    pub fn non_finite(&self, place: Place, vertex: usize, value: f64) -> MeshError {
        MeshError::NonFinite {
            path: self.p(),
            place,
            vertex,
            value,
        }
    }

    pub fn out_of_range(
        &self,
        place: Place,
        face: usize,
        index: i64,
        vertex_count: usize,
    ) -> MeshError {
        MeshError::IndexOutOfRange {
            path: self.p(),
            place,
            face,
            index,
            vertex_count,
        }
    }

    /// Checks a header count against the limit and against how many bytes remain
    /// (`min_bytes_each` is the least space one element can take).
    pub fn check_count(
        &self,
        place: Place,
        element: &str,
        count: u64,
        limit: usize,
        min_bytes_each: u64,
        bytes_left: u64,
    ) -> Result<usize, MeshError> {
        let what: &'static str = if element.starts_with('v') {
            "vertices"
        } else {
            "faces"
        };
        if count > limit as u64 {
            return Err(MeshError::TooLarge {
                path: self.p(),
                place,
                what,
                count,
                limit: limit as u64,
            });
        }
        let need = (count as u128) * (min_bytes_each as u128);
        if need > bytes_left as u128 + 1 {
            return Err(MeshError::AbsurdCount {
                path: self.p(),
                place,
                element: element.to_string(),
                count,
                why: format!("needing at least {need} bytes, but only {bytes_left} bytes follow"),
            });
        }
        Ok(count as usize)
    }

    /// Appends a polygon as a triangle fan, counting what was done.
    #[inline]
    pub fn push_polygon(
        &self,
        raw: &mut RawMesh,
        poly: &[u32],
        place: Place,
    ) -> Result<(), MeshError> {
        if poly.len() < 3 {
            raw.short_polygons += 1;
            return Ok(());
        }
        if poly.len() > 3 {
            raw.polygons_triangulated += 1;
        }
        if raw.faces.len() + poly.len() - 2 > self.opts.max_faces {
            return Err(MeshError::TooLarge {
                path: self.p(),
                place,
                what: "triangles",
                count: (raw.faces.len() + poly.len() - 2) as u64,
                limit: self.opts.max_faces as u64,
            });
        }
        let a = poly[0];
        for w in poly[1..].windows(2) {
            raw.faces.push([a, w[0], w[1]]);
        }
        Ok(())
    }
}

/// Loads a mesh file with default options. See [`load_with`].
pub fn load(path: &Path) -> Result<LoadedMesh, MeshError> {
    load_with(path, &LoadOptions::default())
}

/// Loads and cleans a mesh file.
pub fn load_with(path: &Path, opts: &LoadOptions) -> Result<LoadedMesh, MeshError> {
    let bytes = std::fs::read(path).map_err(|source| MeshError::Io {
        path: path.to_path_buf(),
        op: "cannot read",
        source,
    })?;
    load_bytes(&bytes, path, opts)
}

/// Parses and cleans mesh bytes already in memory; `path` names them in errors and its
/// extension picks the format (unless `opts.format` does).
pub fn load_bytes(bytes: &[u8], path: &Path, opts: &LoadOptions) -> Result<LoadedMesh, MeshError> {
    let by_ext = Format::from_extension(path);
    // Content with a clear signature beats a wrong extension (a PLY saved as .obj),
    // with a warning; OBJ has no signature, so it is only ever taken from the name or
    // as the last guess.
    let by_magic = Format::signature(bytes);
    let chosen = match (by_ext, by_magic) {
        (Some(e), Some(m)) if e != m => {
            tracing::warn!(
                path = %path.display(),
                "extension says {e:?} but the content is {m:?}; reading it as {m:?}"
            );
            Some(m)
        }
        (Some(e), _) => Some(e),
        (None, m) => m.or_else(|| Format::sniff(bytes)),
    };
    let format = opts
        .format
        .or(chosen)
        .ok_or_else(|| MeshError::Unsupported {
            path: path.to_path_buf(),
            what: "unknown extension and the content looks like none of PLY, OBJ, OFF, STL".into(),
        })?;
    if bytes.is_empty() {
        return Err(MeshError::Empty {
            path: path.to_path_buf(),
            what: "the file is empty (0 bytes)".into(),
        });
    }
    let ctx = Ctx { path, opts };
    let raw = match format {
        Format::Ply => ply::parse(bytes, &ctx)?,
        Format::Obj => obj::parse(bytes, &ctx)?,
        Format::Off => off::parse(bytes, &ctx)?,
        Format::Stl => stl::parse(bytes, &ctx)?,
    };
    finish(raw, format, &ctx)
}

fn finish(raw: RawMesh, format: Format, ctx: &Ctx) -> Result<LoadedMesh, MeshError> {
    if raw.faces.is_empty() {
        return Err(MeshError::Empty {
            path: ctx.p(),
            what: format!(
                "{} vertices but no faces with 3 or more corners ({} shorter polygons)",
                raw.file_vertices, raw.short_polygons
            ),
        });
    }
    let source = raw
        .source_index
        .unwrap_or_else(|| (0..raw.positions.len() as u32).collect());
    let (mesh, mut report) =
        clean_with_source(raw.positions, raw.faces, source, &ctx.opts.clean_options());
    report.welded_vertices = raw.welded_vertices;
    report.polygons_triangulated = raw.polygons_triangulated;
    report.short_polygons_dropped = raw.short_polygons;
    report.log_as(ctx.path, ctx.opts.report_log);
    if mesh.faces.is_empty() {
        return Err(MeshError::Empty {
            path: ctx.p(),
            what: format!(
                "all {} faces were degenerate or duplicates",
                report.input_faces
            ),
        });
    }
    Ok(LoadedMesh {
        mesh,
        report,
        file_vertices: raw.file_vertices,
        file_faces: raw.file_faces,
        format,
    })
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename,
/// so that a watcher never sees a half-written mesh.
pub(crate) fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn std::io::Write) -> std::io::Result<()>,
) -> Result<(), MeshError> {
    use std::io::Write;
    let io_err = |op: &'static str| {
        move |source| MeshError::Io {
            path: path.to_path_buf(),
            op,
            source,
        }
    };
    let name = path.file_name().ok_or_else(|| MeshError::InvalidArgument {
        path: path.to_path_buf(),
        what: "the output path has no file name".into(),
    })?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".tmp{}", std::process::id()));
    let tmp = path.with_file_name(tmp_name);
    let result = (|| {
        let file = std::fs::File::create(&tmp)?;
        let mut w = std::io::BufWriter::with_capacity(1 << 16, file);
        write(&mut w)?;
        w.flush()?;
        w.get_ref().sync_data()?;
        Ok(())
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(io_err("cannot write")(e));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io_err("cannot rename the temporary file onto")(e)
    })
}

/// Checks that per-vertex colours match the mesh.
pub(crate) fn check_colors(
    path: &Path,
    mesh: &Mesh,
    colors: Option<&[[u8; 3]]>,
) -> Result<(), MeshError> {
    if let Some(c) = colors {
        if c.len() != mesh.vertex_count() {
            return Err(MeshError::InvalidArgument {
                path: path.to_path_buf(),
                what: format!(
                    "{} colours given for {} vertices",
                    c.len(),
                    mesh.vertex_count()
                ),
            });
        }
    }
    let n = mesh.vertex_count();
    if let Some(bad) = mesh.faces.iter().flatten().find(|&&i| i as usize >= n) {
        return Err(MeshError::InvalidArgument {
            path: path.to_path_buf(),
            what: format!("a face refers to vertex {bad}, but the mesh has {n} vertices"),
        });
    }
    Ok(())
}
