//! Action chunks and the buffer that interpolates between their samples.
//!
//! A [`Chunk`] is what a policy sends: timestamped [`Sample`]s of the reference pose X^r, the
//! reference wrench F^r and the gripper targets. The [`ChunkBuffer`] holds the reference from
//! now on and gives it at any time: linear interpolation for position, wrench and grip values,
//! slerp along the shortest arc for rotation.
//!
//! # A new chunk at time `t_a` (its arrival, the tick that polls it)
//!
//! With `t_0 … t_n` its sample times and `blend` the buffer's blend time (> 0):
//!
//! * **Entirely in the past** (`t_n ≤ t_a`): dropped and counted ([`Arrival::Dropped`]); the old
//!   reference goes on.
//! * **Otherwise** it replaces the rest of the old reference. The new reference starts at the
//!   current one, the old buffer's value at `t_a`, and reaches the chunk at
//!   `t_b = max(t_0, min(t_a + blend, t_n))`, interpolating from the current value to the
//!   chunk's value at `t_b`; from `t_b` on it is the chunk. So the reference never jumps:
//!   an on-time chunk (`t_0 ≥ t_a + blend`) is joined at its first sample, a chunk that starts
//!   soon or is late ([`Arrival::Late`], `t_0 < t_a`) is joined over `blend` seconds, and its
//!   samples before `t_b` are skipped.
//! * **The first chunk** has no current reference to start from: the reference is the chunk's
//!   first sample until `t_0`, then the chunk (the task sees its inputs' defaults before it).
//!
//! After the last sample the buffer has run out ([`Lookup::Exhausted`]); the
//! [`super::StreamSource`] turns that into a watchdog stop.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use thiserror::Error;

/// How far a quaternion's norm may be from 1 before a sample is refused (it is then
/// normalized).
pub const QUATERNION_NORM_TOLERANCE: f64 = 1e-3;

/// A pose: position and orientation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Position (m).
    pub position: Vector3<f64>,
    /// Orientation.
    pub rotation: UnitQuaternion<f64>,
}

/// A wrench: force then torque.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wrench {
    /// Force (N).
    pub force: Vector3<f64>,
    /// Torque (N·m).
    pub torque: Vector3<f64>,
}

/// One reference sample. A field that is `None` is not part of the stream's reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time (s, the run's time).
    pub t: f64,
    /// Reference pose X^r.
    pub pose: Option<Pose>,
    /// Reference wrench F^r.
    pub wrench: Option<Wrench>,
    /// Gripper width target (m).
    pub grip_width: Option<f64>,
    /// Gripper force target (N, the gripper's sign convention).
    pub grip_force: Option<f64>,
}

impl Sample {
    /// A sample at `t` with no fields.
    pub fn at(t: f64) -> Sample {
        Sample {
            t,
            pose: None,
            wrench: None,
            grip_width: None,
            grip_force: None,
        }
    }

    /// Names of the fields it carries, in the order `pose`, `wrench`, `grip_width`,
    /// `grip_force`.
    pub fn fields(&self) -> Vec<&'static str> {
        let mut f = Vec::new();
        if self.pose.is_some() {
            f.push("pose");
        }
        if self.wrench.is_some() {
            f.push("wrench");
        }
        if self.grip_width.is_some() {
            f.push("grip_width");
        }
        if self.grip_force.is_some() {
            f.push("grip_force");
        }
        f
    }

    fn is_finite(&self) -> bool {
        let v = |x: &Vector3<f64>| x.iter().all(|c| c.is_finite());
        self.t.is_finite()
            && self
                .pose
                .is_none_or(|p| v(&p.position) && p.rotation.coords.iter().all(|c| c.is_finite()))
            && self.wrench.is_none_or(|w| v(&w.force) && v(&w.torque))
            && self.grip_width.is_none_or(f64::is_finite)
            && self.grip_force.is_none_or(f64::is_finite)
    }
}

/// Makes a unit quaternion from `(x, y, z, w)`, refusing a norm further than
/// [`QUATERNION_NORM_TOLERANCE`] from 1 (a wrong component order or a missing normalization
/// usually shows that way).
pub fn quaternion(x: f64, y: f64, z: f64, w: f64) -> Result<UnitQuaternion<f64>, ChunkError> {
    let q = Quaternion::new(w, x, y, z);
    let norm = q.norm();
    if !(norm.is_finite() && (norm - 1.0).abs() <= QUATERNION_NORM_TOLERANCE) {
        return Err(ChunkError::NotUnit { norm });
    }
    Ok(UnitQuaternion::from_quaternion(q))
}

/// Spherical linear interpolation from `a` (u = 0) to `b` (u = 1) along the shortest arc
/// (`b` and `−b` are the same rotation; the one nearer `a` is used).
pub fn slerp(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>, u: f64) -> UnitQuaternion<f64> {
    // The ends exactly, so that a held sample keeps its value bit for bit.
    if u <= 0.0 {
        return *a;
    }
    if u >= 1.0 {
        return *b;
    }
    let (qa, mut qb) = (a.into_inner(), b.into_inner());
    let mut dot = qa.dot(&qb);
    if dot < 0.0 {
        qb = -qb;
        dot = -dot;
    }
    // Near-identical rotations: sin θ → 0, the normalized linear blend is exact to O(θ³).
    if dot > 1.0 - 1e-12 {
        return UnitQuaternion::from_quaternion(qa * (1.0 - u) + qb * u);
    }
    let theta = dot.min(1.0).acos();
    let s = theta.sin();
    let q = qa * (((1.0 - u) * theta).sin() / s) + qb * ((u * theta).sin() / s);
    UnitQuaternion::from_quaternion(q)
}

/// The sample between `a` and `b` at time `t` (clamped to `[a.t, b.t]`): linear for position,
/// wrench and grip values, slerp for rotation. A field only one of them has is taken from it.
pub fn interpolate(a: &Sample, b: &Sample, t: f64) -> Sample {
    let span = b.t - a.t;
    let u = if span > 0.0 {
        ((t - a.t) / span).clamp(0.0, 1.0)
    } else {
        1.0
    };
    let lerp = |x: f64, y: f64| x + u * (y - x);
    fn both<T: Copy>(x: Option<T>, y: Option<T>, f: impl Fn(T, T) -> T) -> Option<T> {
        match (x, y) {
            (Some(x), Some(y)) => Some(f(x, y)),
            (x, y) => x.or(y),
        }
    }
    Sample {
        t: a.t + u * span,
        pose: both(a.pose, b.pose, |p, q| Pose {
            position: p.position.lerp(&q.position, u),
            rotation: slerp(&p.rotation, &q.rotation, u),
        }),
        wrench: both(a.wrench, b.wrench, |w, v| Wrench {
            force: w.force.lerp(&v.force, u),
            torque: w.torque.lerp(&v.torque, u),
        }),
        grip_width: both(a.grip_width, b.grip_width, lerp),
        grip_force: both(a.grip_force, b.grip_force, lerp),
    }
}

/// Why a chunk was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ChunkError {
    /// No samples.
    #[error("a chunk needs at least one sample")]
    Empty,
    /// Sample times not finite or not strictly increasing.
    #[error("sample {index}: time {t} must be finite and after the previous sample's {previous}")]
    BadTime {
        /// 0-based sample index.
        index: usize,
        /// Its time.
        t: f64,
        /// The previous sample's time (−inf for the first).
        previous: f64,
    },
    /// A value is NaN or infinite.
    #[error("sample {index}: a value is not finite")]
    NonFinite {
        /// 0-based sample index.
        index: usize,
    },
    /// The samples do not all carry the same fields.
    #[error("sample {index} carries [{found}] but sample 0 carries [{expected}]; every sample of a chunk carries the same fields")]
    MixedFields {
        /// 0-based sample index.
        index: usize,
        /// Fields of this sample.
        found: String,
        /// Fields of sample 0.
        expected: String,
    },
    /// A quaternion far from unit norm.
    #[error("quaternion norm {norm} is not 1 (expected x, y, z, w of a unit quaternion)")]
    NotUnit {
        /// Its norm.
        norm: f64,
    },
}

/// A checked action chunk: samples with strictly increasing finite times, all carrying the
/// same fields.
#[derive(Debug, Clone, PartialEq)]
pub struct Chunk {
    samples: Vec<Sample>,
}

impl Chunk {
    /// Checks and wraps `samples`.
    pub fn new(samples: Vec<Sample>) -> Result<Chunk, ChunkError> {
        let first = samples.first().ok_or(ChunkError::Empty)?;
        let fields = first.fields();
        let mut previous = f64::NEG_INFINITY;
        for (index, s) in samples.iter().enumerate() {
            if !(s.t.is_finite() && s.t > previous) {
                return Err(ChunkError::BadTime {
                    index,
                    t: s.t,
                    previous,
                });
            }
            if !s.is_finite() {
                return Err(ChunkError::NonFinite { index });
            }
            if s.fields() != fields {
                return Err(ChunkError::MixedFields {
                    index,
                    found: s.fields().join(", "),
                    expected: fields.join(", "),
                });
            }
            previous = s.t;
        }
        Ok(Chunk { samples })
    }

    /// Its samples, in time order.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// Time of the first sample.
    pub fn start(&self) -> f64 {
        self.samples[0].t
    }

    /// Time of the last sample.
    pub fn end(&self) -> f64 {
        self.samples[self.samples.len() - 1].t
    }

    /// Fields every sample carries.
    pub fn fields(&self) -> Vec<&'static str> {
        self.samples[0].fields()
    }

    /// The chunk's reference at `t`, held at the ends outside `[start, end]`.
    pub fn sample(&self, t: f64) -> Sample {
        interpolate_in(&self.samples, t)
    }
}

/// Interpolates in time-ordered `samples` (non-empty), holding the ends.
fn interpolate_in(samples: &[Sample], t: f64) -> Sample {
    let i = samples.partition_point(|s| s.t <= t);
    if i == 0 {
        return Sample { t, ..samples[0] };
    }
    if i == samples.len() {
        return Sample {
            t,
            ..samples[i - 1]
        };
    }
    interpolate(&samples[i - 1], &samples[i], t)
}

/// What the buffer did with a chunk.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Arrival {
    /// It starts at or after its arrival.
    OnTime,
    /// It started before its arrival but ends after it: joined by blending.
    Late {
        /// How long before the arrival it started (s).
        by: f64,
    },
    /// It ended at or before its arrival: dropped.
    Dropped,
}

/// What the buffer holds at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Lookup {
    /// No chunk yet.
    Empty,
    /// The reference.
    Value(Sample),
    /// The time is after the last sample: the buffer has run out.
    Exhausted {
        /// Time of the last sample.
        end: f64,
    },
}

/// Chunks received, by what happened to them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ArrivalCounts {
    /// Joined on time.
    pub on_time: u64,
    /// Joined late, by blending.
    pub late: u64,
    /// Dropped: entirely in the past.
    pub dropped: u64,
}

/// Errors of the buffer's settings.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BufferError {
    /// The blend time is not positive and finite.
    #[error("the blend time must be positive and finite, got {0}")]
    BadBlend(f64),
}

/// Default blend time (s): how long a late chunk takes to be joined.
pub const DEFAULT_BLEND: f64 = 0.1;

/// The reference from now on, built from the chunks received (see the module docs).
#[derive(Debug, Clone)]
pub struct ChunkBuffer {
    samples: Vec<Sample>,
    blend: f64,
    counts: ArrivalCounts,
}

impl ChunkBuffer {
    /// An empty buffer that joins late chunks over `blend` seconds.
    pub fn new(blend: f64) -> Result<ChunkBuffer, BufferError> {
        if !(blend.is_finite() && blend > 0.0) {
            return Err(BufferError::BadBlend(blend));
        }
        Ok(ChunkBuffer {
            samples: Vec::new(),
            blend,
            counts: ArrivalCounts::default(),
        })
    }

    /// The blend time (s).
    pub fn blend(&self) -> f64 {
        self.blend
    }

    /// Chunks received so far, by what happened to them.
    pub fn counts(&self) -> ArrivalCounts {
        self.counts
    }

    /// Time of the last sample held, if any.
    pub fn end(&self) -> Option<f64> {
        self.samples.last().map(|s| s.t)
    }

    /// The samples held (the first is the current reference at the last arrival).
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// Takes `chunk`, arrived at time `now`, in place of the rest of the reference.
    pub fn push(&mut self, now: f64, chunk: &Chunk) -> Arrival {
        if chunk.end() <= now {
            self.counts.dropped += 1;
            return Arrival::Dropped;
        }
        let arrival = if chunk.start() < now {
            self.counts.late += 1;
            Arrival::Late {
                by: now - chunk.start(),
            }
        } else {
            self.counts.on_time += 1;
            Arrival::OnTime
        };
        let current = match self.lookup(now) {
            Lookup::Value(s) => Some(s),
            Lookup::Empty | Lookup::Exhausted { .. } => None,
        };
        let mut samples = Vec::with_capacity(chunk.samples().len() + 2);
        let join = match current {
            Some(c) => {
                samples.push(c);
                chunk.start().max((now + self.blend).min(chunk.end()))
            }
            None => chunk.start().max(now),
        };
        samples.push(chunk.sample(join));
        samples.extend(chunk.samples().iter().filter(|s| s.t > join).copied());
        self.samples = samples;
        arrival
    }

    /// The reference at `t`: held at its first sample before it, [`Lookup::Exhausted`] after
    /// its last.
    pub fn lookup(&self, t: f64) -> Lookup {
        match self.samples.last() {
            None => Lookup::Empty,
            // The slack absorbs k·dt rounding against sample times on the tick grid.
            Some(last) if t > last.t + 1e-9 * t.abs().max(1.0) => Lookup::Exhausted { end: last.t },
            Some(_) => Lookup::Value(interpolate_in(&self.samples, t)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(t: f64, x: f64) -> Sample {
        Sample {
            grip_width: Some(x),
            ..Sample::at(t)
        }
    }

    #[test]
    fn chunks_are_checked() {
        assert_eq!(Chunk::new(vec![]), Err(ChunkError::Empty));
        assert!(matches!(
            Chunk::new(vec![s(0.0, 1.0), s(0.0, 2.0)]),
            Err(ChunkError::BadTime { index: 1, .. })
        ));
        assert!(matches!(
            Chunk::new(vec![s(0.0, 1.0), Sample::at(1.0)]),
            Err(ChunkError::MixedFields { index: 1, .. })
        ));
        assert!(matches!(
            Chunk::new(vec![s(0.0, f64::NAN)]),
            Err(ChunkError::NonFinite { index: 0 })
        ));
        assert!(quaternion(0.0, 0.0, 0.0, 1.0).is_ok());
        assert!(quaternion(0.0, 0.0, 0.0, 2.0).is_err());
        assert!(ChunkBuffer::new(0.0).is_err());
    }

    #[test]
    fn values_before_the_first_and_after_the_last_sample() {
        let mut b = ChunkBuffer::new(0.1).unwrap();
        assert_eq!(b.lookup(0.0), Lookup::Empty);
        let c = Chunk::new(vec![s(1.0, 1.0), s(2.0, 3.0)]).unwrap();
        assert_eq!(b.push(0.5, &c), Arrival::OnTime);
        let at = |b: &ChunkBuffer, t| match b.lookup(t) {
            Lookup::Value(v) => v.grip_width.unwrap(),
            other => panic!("{other:?}"),
        };
        assert_eq!(at(&b, 0.6), 1.0);
        assert!((at(&b, 1.5) - 2.0).abs() < 1e-15);
        assert_eq!(b.lookup(2.1), Lookup::Exhausted { end: 2.0 });
    }
}
