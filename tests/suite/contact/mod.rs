//! Contact: the wrench constraint (seed 002 constraint 4) against the built-in compliant
//! environment, checked in closed form.

mod closed_form;
mod examples;
mod frames;
mod gripper;
