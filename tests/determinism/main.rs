//! determinism integration tests (one binary; modules added per concern).

mod chain;
mod checkpoint;
mod threads;
