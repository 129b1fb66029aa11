//! roller crate.
