//! Right-hand-side benchmarks (filled in with the model issue).
fn main() {}
