//! Robot implementations behind the runtime's robot trait.

pub mod udp;
