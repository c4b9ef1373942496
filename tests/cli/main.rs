//! cli integration tests (one binary; modules added per concern).
//!
//! The tests that run the `granrheo` binary live in the pipeline package
//! (`pipeline/tests/cli.rs`): only there does cargo build the binary for the tests and pass
//! its path (`CARGO_BIN_EXE_granrheo`); run them with `cargo test --release -p
//! granrheo-pipeline --test cli`.
