//! What the noise reader finds (placeholder, filled in by its conversion).
