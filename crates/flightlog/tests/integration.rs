//! Every integration test of this package in one binary, a module per file: one link instead
//! of one per file, which was most of CI's time. The allocation-counting tests stay binaries
//! of their own (a global allocator is per process, and other tests would count).

mod common;
mod synth;

mod cdr_layout;
mod dataflash_reader;
mod dataflash_real;
mod error_messages;
mod flight;
mod flight_robustness;
mod fuzz_regressions;
mod killed_writer;
mod reader;
mod real_files;
mod real_logs;
mod robustness;
mod roundtrip;
mod tlog_reader;
mod ulog_reader;
