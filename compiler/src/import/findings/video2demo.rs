//! What the video2demo reader finds (placeholder, filled in by its conversion).
