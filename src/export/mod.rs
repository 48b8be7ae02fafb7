//! Per-frame track files, CSV and summaries, written atomically through a `Sink`.
