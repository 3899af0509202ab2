//! Who feeds each of the task's inputs: a replayed file, the stream, a followed trajectory,
//! the torque estimate, or the robot. One place decides it, for the checks and for the
//! network robot's channels alike.

use super::SessionError;
use crate::expr::{InputId, InputInfo, Type};
use crate::stream::StreamError;

/// The inputs each source other than the robot feeds, by name.
#[derive(Debug, Default)]
pub(crate) struct Feeds {
    pub(crate) replayed: Vec<String>,
    pub(crate) streamed: Vec<String>,
    pub(crate) followed: Vec<String>,
    pub(crate) estimated: Vec<String>,
}

impl Feeds {
    /// Refuses an input that two sources feed.
    pub(crate) fn check_fed_once(&self) -> Result<(), SessionError> {
        // Kept as the stream's own error, as `tasl run` has always reported it.
        if let Some(name) = self.streamed.iter().find(|n| self.replayed.contains(n)) {
            return Err(StreamError::FedTwice(name.clone()).into());
        }
        let sources = [
            ("--inputs", &self.replayed),
            ("the stream", &self.streamed),
            ("--follow", &self.followed),
            ("--wrench-from-torques", &self.estimated),
        ];
        for (i, (a, fed_a)) in sources.iter().enumerate() {
            for (b, fed_b) in &sources[i + 1..] {
                if let Some(name) = fed_a.iter().find(|n| fed_b.contains(n)) {
                    return Err(SessionError::FedTwice {
                        input: name.clone(),
                        first: a,
                        second: b,
                    });
                }
            }
        }
        Ok(())
    }

    /// Whether a source other than the robot feeds `name`.
    pub(crate) fn fed_elsewhere(&self, name: &str) -> bool {
        [
            &self.replayed,
            &self.streamed,
            &self.followed,
            &self.estimated,
        ]
        .iter()
        .any(|fed| fed.iter().any(|n| n == name))
    }

    /// The inputs a network robot feeds: every input the protocol carries that no other
    /// source feeds, in declaration order.
    pub(crate) fn robot_channels(&self, inputs: &[InputInfo]) -> Vec<(InputId, String, Type)> {
        inputs
            .iter()
            .enumerate()
            .filter(|(_, info)| {
                crate::backends::udp::channel_type(info.default.ty()).is_some()
                    && !self.fed_elsewhere(&info.name)
            })
            .map(|(i, info)| (InputId(i as u32), info.name.clone(), info.default.ty()))
            .collect()
    }
}
