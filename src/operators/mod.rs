//! Cotangent Laplace–Beltrami stiffness matrix and lumped mass matrix.
