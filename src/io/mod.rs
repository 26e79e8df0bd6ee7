//! Probe file formats.
