//! What the json reader finds (placeholder, filled in by its conversion).
