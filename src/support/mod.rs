//! Small helpers every stage uses: reading the files users give tasl (with size limits and
//! errors that name the file), CSV tables, did-you-mean suggestions for misspelt names, and
//! the tridiagonal solve of both spline kinds. The command line and the Python package use
//! the file reading and the suggestions too, so that every client words these errors alike.

pub mod csv;
pub mod input_file;
pub mod random;
pub mod suggest;
pub(crate) mod tridiagonal;
