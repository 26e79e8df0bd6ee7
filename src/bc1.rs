//! BC1 (placeholder)
