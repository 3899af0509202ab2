//! Compiled controllers: constraint rows (eqs. 11–13), limits, allocation of the tick.

mod arms;
mod braking_soak;
mod constraints;
mod damping;
mod fast_path;
mod motion_limits;
mod noalloc;
mod priorities;
mod shaping;
mod task_levels;
