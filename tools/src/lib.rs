//! Shared helpers for the epuckd benchmark and experiment binaries.
