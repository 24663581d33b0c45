//! What the gpt4v reader finds (placeholder, filled in by its conversion).
