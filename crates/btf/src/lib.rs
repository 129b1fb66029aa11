//! btf crate.
