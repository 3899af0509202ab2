//! `tasl check`.
