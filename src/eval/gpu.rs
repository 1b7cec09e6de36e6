//! GPU evaluator (wgpu).
