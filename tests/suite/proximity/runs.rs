//! Closed-loop avoidance runs.
