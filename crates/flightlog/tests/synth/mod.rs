//! Synthetic ULog, tlog and DataFlash files built byte by byte for the tests, plus the
//! real-data folder.
#![allow(dead_code)]

pub mod dataflash;
pub mod tlog;
pub mod ulog;

use std::path::PathBuf;

/// `shared/data/real` beside the checkout, or `None` (with a printed reason) when absent.
pub fn real_data_dir() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/real");
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!("skipping: real data folder {} is absent", dir.display());
        None
    }
}

/// A small deterministic generator (SplitMix64) so the damage tests are reproducible.
pub struct SplitMix(pub u64);

impl SplitMix {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    pub fn bytes(&mut self, n: usize) -> Vec<u8> {
        (0..n).map(|_| self.next_u64() as u8).collect()
    }
}
