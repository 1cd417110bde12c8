//! Main-lens optics: surfaces, lens files, exact ray tracing, paraxial analysis, focus and zoom.
