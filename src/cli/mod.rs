pub mod generate;
pub mod learn;
