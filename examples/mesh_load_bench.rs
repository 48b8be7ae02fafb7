//! Mesh loading speed: median wall time of `mesh::io::load` (parse + clean-up +
//! topology report) per file, as JSON lines. Frames are loaded continuously, so this
//! is the per-frame input cost.
//!
//! ```text
//! cargo run --release --example mesh_load_bench [-- FILE ...]
//! ```
//! Without arguments it uses the real meshes in `../shared/data` and PLY copies of
//! `cgal/man.off` (binary and ASCII) written to a temporary folder (`$HKT_SHARED_DATA`
//! overrides the data folder).

use hkt_track::mesh::io::{load, save_ply};
use std::path::PathBuf;
use std::time::Instant;

fn main() {
    let mut files: Vec<PathBuf> = std::env::args().skip(1).map(PathBuf::from).collect();
    let tmp = std::env::temp_dir().join(format!("hkt_mesh_bench_{}", std::process::id()));
    if files.is_empty() {
        let root = std::env::var("HKT_SHARED_DATA")
            .map(PathBuf::from)
            .unwrap_or_else(|_| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data"));
        if !root.is_dir() {
            eprintln!(
                "no data folder {} (set HKT_SHARED_DATA or pass files)",
                root.display()
            );
            std::process::exit(2);
        }
        for f in [
            "cgal/man.off",
            "cgal/armadillo.off",
            "makehuman/notoes.obj",
            "scans/james.obj",
            "dog/SKINbody.stl",
        ] {
            files.push(root.join(f));
        }
        std::fs::create_dir_all(&tmp).unwrap();
        let man = load(&root.join("cgal/man.off")).expect("man.off").mesh;
        let bin = tmp.join("man_binary.ply");
        save_ply(&bin, &man, None).unwrap();
        files.push(bin);
        // ASCII PLY by hand (the library writes binary only).
        let mut s = format!(
            "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
            man.vertex_count(),
            man.face_count()
        );
        for p in &man.positions {
            s.push_str(&format!(
                "{} {} {}\n",
                p[0] as f32, p[1] as f32, p[2] as f32
            ));
        }
        for f in &man.faces {
            s.push_str(&format!("3 {} {} {}\n", f[0], f[1], f[2]));
        }
        let asc = tmp.join("man_ascii.ply");
        std::fs::write(&asc, s).unwrap();
        files.push(asc);
    }
    for f in &files {
        let bytes = std::fs::metadata(f).map(|m| m.len()).unwrap_or(0);
        let first = match load(f) {
            Ok(m) => m,
            Err(e) => {
                eprintln!("{e}");
                continue;
            }
        };
        let runs = 15;
        let mut ms: Vec<f64> = (0..runs)
            .map(|_| {
                let t = Instant::now();
                let m = load(f).unwrap();
                std::hint::black_box(&m);
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        ms.sort_by(|a, b| a.total_cmp(b));
        println!(
            "{{\"file\":\"{}\",\"bytes\":{},\"vertices\":{},\"faces\":{},\"runs\":{},\"median_ms\":{:.3},\"min_ms\":{:.3},\"max_ms\":{:.3}}}",
            f.display(),
            bytes,
            first.mesh.vertex_count(),
            first.mesh.face_count(),
            runs,
            ms[runs / 2],
            ms[0],
            ms[runs - 1]
        );
    }
    let _ = std::fs::remove_dir_all(&tmp);
}
