//! Streaming of reference chunks (src/stream): interpolation, chunk replacement and late
//! chunks, the stream watchdog, `tasl run --stream-file/--stream`, the admittance task against
//! the closed form, and the Python client end to end.

mod admittance;
mod buffer;
mod cli;
mod follow;
mod gripper;
mod interpolation;
mod python;
mod watchdog;
