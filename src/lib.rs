//! rotorfdi
