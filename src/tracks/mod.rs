//! Chaining per-frame matches into tracks that keep identity over long sequences.
