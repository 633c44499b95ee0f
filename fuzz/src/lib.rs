//! Fuzzing rotorfdi's readers on the stable toolchain.
//!
//! # Why not cargo-fuzz
//!
//! cargo-fuzz and AFL need a nightly compiler or LLVM tooling this project's machines and CI
//! do not have, and the readers must be fuzzed where they are built: in `cargo test`. So this
//! crate is a small engine of its own, on stable, with no dependencies beyond the crates it
//! fuzzes. What it gives up is coverage feedback; what stands in for it is knowledge of the
//! formats. The bugs that matter in file readers are length fields that lie, files cut at a
//! record boundary, records repeated or spliced from another file. [`frames`] finds each
//! seed's records and length fields, and [`mutate`] aims at them (truncation at every
//! boundary, huge lengths, duplicated and deleted records, splices) beside the blind bit
//! flips and byte edits. A cheap proxy for coverage keeps the corpus growing: a mutant that
//! makes the target return a result class not seen before (a new error kind, or `ok` with
//! attitude where there was none) joins the corpus and is mutated further.
//!
//! # What a target is
//!
//! A [`Target`] takes arbitrary bytes and drives one reader the way the product does: the
//! flight-log readers also through format detection, the weight loader through one inference
//! step, the TOML loaders through what is computed from a loaded airframe or scenario. Any
//! return value passes; a panic fails. The readers promise never to panic on input, and
//! `rotorfdi replay` runs them on whatever a user hands it.
//!
//! # Reproducible by construction
//!
//! One `u64` seed fixes the whole campaign ([`rng`] is SplitMix64, not a crate whose stream
//! could change), seeds are loaded in name order, and every panic is caught
//! ([`engine::run_caught`]) and its input saved under `fuzz/crashes/<target>/`, so a failure
//! in CI is replayed by rerunning the same command or by feeding the saved file to the target.
//! What cannot be caught is an abort (allocation failure, stack overflow); rerunning with the
//! same seed reproduces it, which is why time budgets are for exploration and execution budgets
//! for tests.
//!
//! # Seeds
//!
//! The committed corpus (`fuzz/corpus/<target>/`, under 2 MB) holds small files our own code
//! generates ([`seeds`]) plus real files whose licence allows redistribution; real logs without
//! such a licence are read from `shared/` at run time ([`corpus`]), and skipped with a printed
//! reason when it is absent.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod corpus;
pub mod engine;
pub mod frames;
pub mod mutate;
pub mod rng;
pub mod seeds;
pub mod targets;

pub use engine::{Budget, Campaign, Crash, Report, fuzz, run_caught};
pub use targets::Target;
