//! What the demo2code reader finds (placeholder, filled in by its conversion).
