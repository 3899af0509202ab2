//! The task language: obstacles and distance constraints.
