//! Heat kernel signature (HKS) and multi-scale feature points.
