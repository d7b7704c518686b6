//! Batched stepping (being written).
