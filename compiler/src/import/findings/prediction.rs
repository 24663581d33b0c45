//! What the prediction reader finds (placeholder, filled in by its conversion).
