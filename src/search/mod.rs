//! Neighbour search: the particle set, the spatial indices over it (a k-d tree, built on first
//! use, and a uniform cell list for one fixed `h`), an optional periodic box both wrap around,
//! and the neighbourhood of one target — the offsets, volumes and smoothing lengths the
//! per-target solve reads.
//!
//! Imports only the foundation (`error`, `multi_index`, `kernel`), never a layer above.

pub(crate) mod cells;
pub(crate) mod counting;
pub mod index;
pub mod neighbourhood;
pub mod particles;
pub mod periodic;
