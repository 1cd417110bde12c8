//! The paper's experiments I–V and the report harness.
