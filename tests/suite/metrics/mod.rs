//! Force-imitation metrics (seed 001, section 5.1.3) against scipy and closed forms, and the
//! `tasl eval` and `tasl plot` commands.

mod bootstrap;
mod cli;
mod closed_form;
mod scipy;
