//! Small helpers every stage uses: reading the files users give tasl (with size limits and
//! errors that name the file), CSV tables, and did-you-mean suggestions for misspelt names.

pub mod csv;
pub mod input_file;
pub mod random;
pub mod suggest;
