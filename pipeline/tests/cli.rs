//! End-to-end tests of the `granrheo` binary on a tiny real campaign
//! (`tests/fixtures/tiny.toml`: the real engine and analysis, 4 cases, a few seconds).
//!
//! They live in the pipeline package (not the workspace `tests` crate) because only here does
//! cargo build the binary for the tests and hand over its path (`CARGO_BIN_EXE_granrheo`).
//! One test binary; one module per concern.

mod cli {
    pub mod support;

    mod cache_behaviour;
    mod chain;
    mod checkpoint;
    mod concurrency;
    mod cost;
    mod determinism;
    mod lammps;
    mod manifest_edits;
    mod reliability;
    mod share;
    mod smoke;
    mod usage;
    mod viewers;
    mod work;
}
