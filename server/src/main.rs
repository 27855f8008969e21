//! The `slosh` binary (CLI lands with the model issue).
fn main() {}
