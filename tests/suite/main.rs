//! The integration suite, one test binary (the files were 33 binaries, each linking the
//! library and compiling the shared helpers again: 152 s of CPU in a clean build against
//! 68 s now).
//!
//! Each module is named by the stage it tests, in the data flow's terms: `mesh_*` (io and
//! clean-up), `spectrum_*`, `matching_*` and `locate_*`, `tracking_*`, and around them
//! `simulate_*`, `eval_*`, `render_*` and `daemon_*`. The `*_real*` modules hold
//! the `#[ignore]`d real-data suite over `../shared/data` (run it with `cargo test --
//! --ignored`); everything else needs only the repository.
//!
//! Run one file's tests by its module path, e.g. `cargo test tracking_ci::`.
//!
//! Tests share this process, so none may depend on process-wide state that the others
//! touch: `tests/spectrum_pool.rs`, which counts the solver's pooled workspaces, keeps
//! its own binary for that reason.

// Shared helpers.
mod matching_util;
mod mesh_util;

mod daemon_cli;
mod eval_geodesic;
mod eval_metrics;
mod eval_pairs;
mod eval_real;
mod eval_runner;
mod eval_score;
mod eval_score_files;
mod locate_ci;
mod matching_capture_ci;
mod matching_ci;
mod matching_cli;
mod matching_real;
mod mesh_clean;
mod mesh_fuzz;
mod mesh_io;
mod mesh_real_data;
mod mesh_roundtrip;
mod render_files;
mod render_pictures;
mod simulate_body;
mod simulate_capture;
mod simulate_sequence;
mod spectrum_capture;
mod spectrum_cli;
mod spectrum_count;
mod spectrum_dense;
mod spectrum_dirichlet;
mod spectrum_interior;
mod spectrum_sphere;
mod spectrum_warm;
mod tracking_ci;
