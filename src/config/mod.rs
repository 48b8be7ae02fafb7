//! Configuration file (`config/hkt-track.toml`): every knob with its default.
