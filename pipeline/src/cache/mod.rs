//! The content-addressed cache (DESIGN §6): one directory per stage key with Parquet files
//! and `meta.toml`, atomic writes, blake3 verification on every read, per-key locks between
//! processes, verification and garbage collection of a whole results directory, and bundles
//! that carry entries to another machine checksum-verified.

pub mod bundle;
pub mod checkpoint;
pub mod exported;
pub mod lock;
pub mod meta;
pub mod nodes;
pub mod store;
pub mod verify;

pub use lock::KeyLock;
pub use meta::{EntryMeta, FileDigest, InputKey};
pub use nodes::NodeRecord;
pub use store::{CacheStore, Entry, EntryInfo, EntryWriter, Lookup};
