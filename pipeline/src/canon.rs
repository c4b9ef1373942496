//! canon (being written).
