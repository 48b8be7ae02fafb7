//! Matrix Market (`.mtx`) export of `L` and `M`, so users can check them in scipy
//! (`scipy.io.mmread`) or MATLAB. Written by hand: coordinate format, real, general
//! (full storage, 1-based indices), 17 significant digits so values round-trip exactly.

use faer::sparse::SparseColMat;
use std::io::{self, BufWriter, Write};
use std::path::Path;

/// Write a sparse matrix in coordinate/real/general format.
pub fn write_sparse(path: &Path, a: &SparseColMat<usize, f64>) -> io::Result<()> {
    let mut w = BufWriter::new(std::fs::File::create(path)?);
    let nnz = a.val().len();
    writeln!(w, "%%MatrixMarket matrix coordinate real general")?;
    writeln!(w, "% written by hkt-track")?;
    writeln!(w, "{} {} {}", a.nrows(), a.ncols(), nnz)?;
    let rows = a.symbolic().row_idx();
    let vals = a.val();
    for j in 0..a.ncols() {
        for p in a.as_ref().col_range(j) {
            writeln!(w, "{} {} {:.17e}", rows[p] + 1, j + 1, vals[p])?;
        }
    }
    w.flush()
}

/// Write a diagonal matrix (given by its diagonal) in coordinate/real/general format.
pub fn write_diagonal(path: &Path, d: &[f64]) -> io::Result<()> {
    let mut w = BufWriter::new(std::fs::File::create(path)?);
    writeln!(w, "%%MatrixMarket matrix coordinate real general")?;
    writeln!(w, "% written by hkt-track (lumped mass, diagonal)")?;
    writeln!(w, "{} {} {}", d.len(), d.len(), d.len())?;
    for (i, v) in d.iter().enumerate() {
        writeln!(w, "{} {} {:.17e}", i + 1, i + 1, v)?;
    }
    w.flush()
}

/// Read back a coordinate-format real matrix (used by tests and for round trips).
pub fn read_sparse(path: &Path) -> io::Result<SparseColMat<usize, f64>> {
    use faer::sparse::Triplet;
    let text = std::fs::read_to_string(path)?;
    let bad = |m: &str| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!("{}: {m}", path.display()),
        )
    };
    let mut lines = text.lines().filter(|l| !l.starts_with('%'));
    let header = lines.next().ok_or_else(|| bad("empty file"))?;
    let dims: Vec<usize> = header
        .split_whitespace()
        .map(|t| t.parse().map_err(|_| bad("bad size line")))
        .collect::<Result<_, _>>()?;
    if dims.len() != 3 {
        return Err(bad("size line needs 3 numbers"));
    }
    let mut trip = Vec::with_capacity(dims[2]);
    for l in lines {
        let t: Vec<&str> = l.split_whitespace().collect();
        if t.len() != 3 {
            return Err(bad("entry line needs 3 fields"));
        }
        let i: usize = t[0].parse().map_err(|_| bad("bad row"))?;
        let j: usize = t[1].parse().map_err(|_| bad("bad col"))?;
        let v: f64 = t[2].parse().map_err(|_| bad("bad value"))?;
        if i == 0 || j == 0 || i > dims[0] || j > dims[1] {
            return Err(bad("index out of range"));
        }
        trip.push(Triplet::new(i - 1, j - 1, v));
    }
    SparseColMat::try_new_from_triplets(dims[0], dims[1], &trip).map_err(|e| bad(&format!("{e:?}")))
}
