//! granrheo-pipeline: manifests, content-addressed DAG and cache, Parquet I/O, progress,
//! figures, the report, and the `granrheo` binary.
//!
//! Module owners during the founding sprint: manifest/canon/key (manifests and keys),
//! error/cache/dag/parquet_io/stages/progress (the DAG and its cache), bench (engine benchmark),
//! figures/report/reference (figures and the report).

pub mod bench;
pub mod cache;
pub mod canon;
pub mod dag;
pub mod error;
pub mod figures;
pub mod key;
pub mod manifest;
pub mod parquet_io;
pub mod progress;
pub mod reference;
pub mod report;
pub mod stages;
pub mod work;
