//! granrheo-pipeline: manifests, content-addressed DAG and cache, Parquet I/O, progress,
//! figures, the report, and the `granrheo` binary.
//!
//! - manifest, canon, key: manifests, canonical bytes and stage keys;
//! - error, cache, dag, parquet_io, stages, progress, work: the DAG, its cache and its budget;
//! - bench: the engine benchmark;
//! - figures, report, reference: figures (which know nothing of the report) and the report.

pub mod bench;
pub mod cache;
pub mod canon;
pub mod cost;
pub mod dag;
pub mod error;
pub mod figures;
pub mod key;
pub mod lammps;
pub mod manifest;
pub mod parquet_io;
pub mod progress;
pub mod reference;
pub mod report;
pub mod snapshot_export;
pub mod stages;
pub mod work;
