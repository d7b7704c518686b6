//! Task (being written).
