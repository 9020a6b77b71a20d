//! Faults (placeholder while written).
