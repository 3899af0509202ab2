//! The network robot: the tasl robot protocol over UDP (`docs/robot-protocol.md`).
//!
//! [`client::UdpRobot`] is tasl's side (`tasl run --robot udp://HOST:PORT`),
//! [`server::RobotSide`] the robot side (`tasl robot-sim`), [`wire`] the message layouts,
//! [`session::LinkSession`] the client as the runtime's robot and clock.

pub mod client;
pub mod server;
pub mod session;
pub mod wire;

pub use client::{ClientSettings, ConnectError, LinkError, LinkStats, UdpRobot};
pub use server::{KinematicServedArm, RobotSide, ServedArm, ServerCounts, ServerSettings};
pub use session::{channel_type, LinkClock, LinkRobot, LinkSession};

/// The names of `names` that `other` lacks, in `names`' order: the joint check that both sides
/// of the handshake make, each against the other's list.
pub(crate) fn lacking<'a>(
    names: impl IntoIterator<Item = &'a str>,
    other: &[&str],
) -> Vec<&'a str> {
    names.into_iter().filter(|n| !other.contains(n)).collect()
}
