//! What the longvil reader finds (placeholder, filled in by its conversion).
