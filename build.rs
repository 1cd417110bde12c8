//! Placeholder: the Embree shim build (detect Embree 3/4, cc, bindgen) lands with the foundation issue.
fn main() {}
