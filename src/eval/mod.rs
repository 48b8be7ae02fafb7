//! Evaluation against ground truth: geodesic error, precision, the paper's Eq. 8.
