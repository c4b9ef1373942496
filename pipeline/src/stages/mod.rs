//! stages (being written).
