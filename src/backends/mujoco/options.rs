//! What a run asks of its MuJoCo world (`tasl run --robot mujoco` and its options).

use std::path::PathBuf;

/// The scene, its sensors and what is recorded from it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MujocoOptions {
    /// The MuJoCo scene (MJCF) the task's URDF robot is put into.
    pub scene: Option<PathBuf>,
    /// `(input, link or site)`: where the F/T sensor feeding a wrench input sits: a URDF link
    /// (a sensor site is added at its origin) or a site of the scene [default: the link
    /// `tool0` if the robot has one, else its last link].
    pub ft_sites: Vec<(String, String)>,
    /// White Gaussian noise on every F/T sensor: standard deviation per axis of the force
    /// (N) and the torque (N·m).
    pub ft_noise: Option<[f64; 2]>,
    /// Linear drift of every F/T sensor's bias in its own axes: force (N/s) then torque
    /// (N·m/s).
    pub ft_drift: Option<[f64; 6]>,
    /// Seed of the F/T sensor noise (sensor k uses seed + k).
    pub ft_seed: u64,
    /// Scene quantities recorded after every step (`body:NAME`, `joint:NAME`, `sensor:NAME`,
    /// `torques`), into scene.csv and the summary's `scene`.
    pub record: Vec<String>,
    /// Values of the scene's `${NAME}` placeholders.
    pub scene_set: Vec<(String, String)>,
    /// `(channel, site, error)`: a simulated vision system feeding the `vector` input channel
    /// with the world position of the scene site, seen once at the start, plus an error drawn
    /// uniformly in the ball of that radius (m).
    pub vision: Vec<(String, String, f64)>,
    /// Seed of the vision error (channel k uses seed + k) [default: `ft_seed`].
    pub vision_seed: Option<u64>,
}

impl MujocoOptions {
    /// The first option given that only a MuJoCo world uses, by its command-line name.
    pub(crate) fn first_given(&self) -> Option<&'static str> {
        [
            (self.scene.is_some(), "--scene"),
            (!self.ft_sites.is_empty(), "--ft-site"),
            (self.ft_noise.is_some(), "--ft-noise"),
            (self.ft_drift.is_some(), "--ft-drift"),
            (!self.scene_set.is_empty(), "--scene-set"),
            (!self.record.is_empty(), "--record"),
            (!self.vision.is_empty(), "--vision"),
        ]
        .into_iter()
        .find_map(|(given, name)| given.then_some(name))
    }
}
