//! Backward path tracing from sensor pixels through MLA and main lens into the Embree scene.
