//! The long-running shell around the library: watch a folder, run the per-frame pipeline.
