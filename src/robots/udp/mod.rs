//! The network robot: the tasl robot protocol over UDP (docs/robot-protocol.md).

pub mod wire;
