//! dag (being written).
