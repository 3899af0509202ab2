//! The expression graph: operations, forward-mode AD against finite differences and dual numbers, allocation.

mod ad;
mod noalloc;
mod node;
mod ops;
