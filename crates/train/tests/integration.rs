//! Every integration test of this package in one binary, a module per file: one link instead
//! of one per file, which was most of CI's time. The allocation-counting tests stay binaries
//! of their own (a global allocator is per process, and other tests would count).

mod common;

mod dataset;
mod members;
mod parity;
mod reallocated;
mod training;
