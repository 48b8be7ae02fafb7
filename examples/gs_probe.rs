//! Block Gram–Schmidt shapes: faer's general product against the streaming kernel of
//! `spectrum::tsgemm` for the projection coefficients `V^T X` (V n x c, X n x 8), and
//! faer's update `X -= V C` against the chunked kernel of the same module, one thread. Prints one
//! JSON object per basis size.
//!
//! ```text
//! cargo run --release --example gs_probe -- [--n N] [--reps R]
//! ```
//! Each figure is the median of R timed repetitions; `gb_per_s` is the bytes of V read
//! per second (the lower bound on traffic: V once).

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par};
use hkt_track::spectrum::tsgemm::{inner_products, subtract_products};
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn time(reps: usize, mut f: impl FnMut()) -> f64 {
    let runs: Vec<f64> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    median(runs)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let opt = |name: &str, default: usize| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .and_then(|v| v.parse().ok())
            .unwrap_or(default)
    };
    let n = opt("--n", 10_000);
    let reps = opt("--reps", 31);
    let b = 8;
    for &c in &[100usize, 200, 300] {
        let v = Mat::<f64>::from_fn(n, c, |i, j| ((i * 7 + j * 13) % 101) as f64 * 0.01);
        let mut x = Mat::<f64>::from_fn(n, b, |i, j| ((i * 3 + j * 5) % 97) as f64 * 0.01);
        let mut out = Mat::<f64>::zeros(c, b);
        let faer_vtx = time(reps, || {
            matmul(
                out.as_mut(),
                Accum::Replace,
                v.transpose(),
                x.as_ref(),
                1.0,
                Par::Seq,
            );
            hkt_track::vzero::clear();
        });
        let kernel_vtx = time(reps, || {
            inner_products(out.as_mut(), v.as_ref(), x.as_ref())
        });
        let coef = Mat::<f64>::from_fn(c, b, |i, j| 1e-12 * (i + j) as f64);
        let faer_update = time(reps, || {
            matmul(
                x.as_mut(),
                Accum::Add,
                v.as_ref(),
                coef.as_ref(),
                -1.0,
                Par::Seq,
            );
            hkt_track::vzero::clear();
        });
        let kernel_update = time(reps, || {
            subtract_products(x.as_mut(), v.as_ref(), coef.as_ref())
        });
        let gb = (n * c * 8) as f64 / 1e9;
        println!(
            "{}",
            serde_json::json!({
                "n": n, "c": c, "b": b, "reps": reps,
                "faer_vtx_ms": faer_vtx, "kernel_vtx_ms": kernel_vtx, "faer_update_ms": faer_update,
                "kernel_update_ms": kernel_update,
                "gb_per_s": {"faer_vtx": gb / faer_vtx * 1e3, "kernel_vtx": gb / kernel_vtx * 1e3,
                             "faer_update": gb / faer_update * 1e3,
                             "kernel_update": gb / kernel_update * 1e3},
            })
        );
    }
}
