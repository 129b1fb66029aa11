//! tracer crate.
