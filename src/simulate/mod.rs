//! Capture simulator: a skinned MakeHuman body seen by a virtual depth camera.
