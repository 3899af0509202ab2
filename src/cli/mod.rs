pub mod learn;
pub mod generate;
