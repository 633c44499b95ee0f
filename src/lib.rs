//! rotorfdi

pub mod detector;
pub use detector::{
    Detector, DetectorConfig, DetectorError, FaultDecision, FaultFlags, Monitor, MonitorEvent,
};
