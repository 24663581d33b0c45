//! What the python reader finds (placeholder, filled in by its conversion).
