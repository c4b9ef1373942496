//! parquet_io (being written).
