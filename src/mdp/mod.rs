//! PURE: the Markov decision process of the paper, section III.

pub mod grid;
