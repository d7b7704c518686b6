//! Disturbances (being written).
