//! Streaming reference pose and wrench from a policy (seed 000, eq. 3 and Algorithm 2).
//!
//! A policy sends action chunks at its own rate (5–10 Hz): timestamped samples of the
//! reference pose X^r, the reference wrench F^r and the gripper's width and force targets.
//! The run interpolates between the samples at every tick and feeds the result into the
//! task's ordinary input channels, so a task reads X^r as a `frame` input and F^r as a
//! `wrench` input (see `tasks/admittance.task`).
//!
//! * [`chunk`]: [`Chunk`], [`Sample`] and the [`ChunkBuffer`] (interpolation, replacement,
//!   late chunks).
//! * [`source`]: the [`StreamSource`], an [`crate::runtime::InputSource`] that maps fields to
//!   inputs and runs the stream watchdog: a stream that sends nothing for longer than its
//!   timeout, or whose reference runs out, stops the run ([`crate::StopReason::Watchdog`],
//!   zero velocity); an `end` message stops it normally.
//! * The feeds: [`tcp`] (the socket protocol of docs/streaming.md), [`FileFeed`] (a file of
//!   the same messages) and [`channel`] (chunks from the library API).
//! * [`wire`]: the line-delimited JSON.
//! * [`joints`]: a joint trajectory (the output of `tasl retarget`) replayed into `q_ref_J`
//!   / `qd_ref_J` inputs.

pub mod chunk;
pub mod joints;
pub mod options;
pub mod source;
pub mod tcp;
pub mod wire;

pub use chunk::{Arrival, Chunk, ChunkBuffer, ChunkError, Lookup, Pose, Sample, Wrench};
pub use source::{
    channel, ChannelFeed, ChunkFeed, ChunkSender, FeedEvent, Field, FileFeed, Reply, StreamCounts,
    StreamError, StreamSettings, StreamSource,
};
