//! figures (being written).
