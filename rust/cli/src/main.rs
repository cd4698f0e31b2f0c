//! covray-cli: render a scene description to EXR.
fn main() {}
