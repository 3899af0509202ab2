//! Progress bars on stderr (only on a terminal), for `tasl run` and `tasl sweep`.

use indicatif::{ProgressBar, ProgressStyle};
use tasl::runtime::{Observer, RecordError, Step, Stepper};
use tasl::solver::QpBackend;

/// A progress bar over `ticks` ticks on stderr, hidden when `visible` is false.
pub fn progress_bar(ticks: u64, visible: bool) -> ProgressBar {
    if !visible {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(ticks);
    if let Ok(style) =
        ProgressStyle::with_template("{bar:40.cyan/blue} {pos}/{len} ticks  {elapsed} (eta {eta})")
    {
        pb.set_style(style);
    }
    pb
}

/// Observer moving a progress bar every 64 ticks.
pub struct Progress<'a>(pub &'a ProgressBar);

impl<B: QpBackend> Observer<B> for Progress<'_> {
    fn step(&mut self, stepper: &Stepper<B>, _: &Step) -> Result<(), RecordError> {
        let k = stepper.tally().ticks - 1;
        if k.is_multiple_of(64) {
            self.0.set_position(k);
        }
        Ok(())
    }
}
