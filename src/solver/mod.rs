//! QP
