//! Light-field pipeline: decode raw SPC images, refocus, focus measures, shift search.
