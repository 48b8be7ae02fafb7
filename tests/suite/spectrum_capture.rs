//! A single-view capture (open, several components, ragged boundary, 9.6k vertices) at
//! the tolerances the tools use: the first Krylov–Schur attempt must verify, so a
//! solver shortcut that stalls residuals (it happened: leaving Gram–Schmidt
//! coefficients of 1e-10 in the basis stalled this frame at 3e-7 against tol 1e-8) fails
//! here instead of hiding behind the retry.

use hkt_track::simulate::{CaptureParams, Motion, SimParams, Simulator};
use hkt_track::spectrum::{solve, EigenParams};

#[test]
fn capture_frame_verifies_on_the_first_attempt_at_tight_and_loose_tolerance() {
    let sim = Simulator::new(SimParams {
        motion: Motion::Dance { seed: 0 },
        capture: CaptureParams {
            noise_edge: 0.01,
            ..Default::default()
        },
        ..Default::default()
    })
    .unwrap();
    let mesh = sim.frame(0).capture.mesh;
    assert!(mesh.vertex_count() > 8_000);
    for tol in [1e-8, 1e-4] {
        let params = EigenParams {
            k: 100,
            tol,
            ..Default::default()
        };
        let (spec, report) = solve(&mesh, &params, None).unwrap();
        assert_eq!(spec.eigenvalues.len(), 100);
        assert!(
            report.max_rel_residual <= tol,
            "tol {tol}: {}",
            report.max_rel_residual
        );
        assert_eq!(
            report.strategy, "krylov-schur",
            "tol {tol}: the first attempt did not verify (rejected: {:?})",
            report.rejected
        );
        assert!(report.zero_eigenvalues >= 2, "a capture has islands");
    }
}
