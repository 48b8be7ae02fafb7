//! PNG pictures without a display: shaded meshes with track dots, timelines, timing plots.
