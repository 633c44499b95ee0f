//! The fault vector `f` of the paper: one boolean per rotor.

use serde::{Deserialize, Serialize};

use super::error::DetectorError;

/// Most rotors [`FaultFlags`] can describe: the mask is one `u64` bit per rotor, the form the
/// flight controller's allocator consumes.
pub const MAX_ROTORS: usize = u64::BITS as usize;

/// One flag per rotor, `true` = failed. Sized from the airframe's partition, never from a
/// constant, so the same code serves 8- and 16-rotor vehicles.
///
/// Motors are numbered from 1 as everywhere else in rotorfdi (airframe files, partitions,
/// model class targets); index 0 of [`FaultFlags::as_slice`] is motor 1.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "Vec<bool>", into = "Vec<bool>")]
pub struct FaultFlags {
    failed: Vec<bool>,
}

impl FaultFlags {
    /// All `rotor_count` rotors healthy. `rotor_count` must be in `1..=MAX_ROTORS`.
    pub fn healthy(rotor_count: usize) -> Result<FaultFlags, DetectorError> {
        if rotor_count == 0 || rotor_count > MAX_ROTORS {
            return Err(DetectorError::RotorCountUnsupported { rotor_count });
        }
        Ok(FaultFlags {
            failed: vec![false; rotor_count],
        })
    }

    /// Number of rotors described (the paper's `N`).
    pub fn len(&self) -> usize {
        self.failed.len()
    }

    /// Always `false`: a flag vector describes at least one rotor. Provided for API symmetry.
    pub fn is_empty(&self) -> bool {
        self.failed.is_empty()
    }

    /// Whether 1-based `motor` is flagged failed; `false` for numbers outside `1..=len()`.
    pub fn is_failed(&self, motor: usize) -> bool {
        motor
            .checked_sub(1)
            .and_then(|index| self.failed.get(index))
            .copied()
            .unwrap_or(false)
    }

    /// Flags 1-based `motor` as failed.
    pub fn set_failed(&mut self, motor: usize) -> Result<(), DetectorError> {
        let rotor_count = self.failed.len();
        let slot = motor
            .checked_sub(1)
            .and_then(|index| self.failed.get_mut(index))
            .ok_or(DetectorError::MotorOutOfRange { motor, rotor_count })?;
        *slot = true;
        Ok(())
    }

    /// Marks 1-based `motor` healthy again (numbers outside `1..=len()` are ignored).
    pub fn set_healthy(&mut self, motor: usize) {
        if let Some(slot) = motor.checked_sub(1).and_then(|i| self.failed.get_mut(i)) {
            *slot = false;
        }
    }

    /// Copies `other`'s flags without allocating; `other` must be for as many rotors (extra or
    /// missing entries are left alone).
    pub fn copy_from(&mut self, other: &FaultFlags) {
        for (mine, theirs) in self.failed.iter_mut().zip(&other.failed) {
            *mine = *theirs;
        }
    }

    /// Marks every rotor healthy again.
    pub fn clear(&mut self) {
        self.failed.fill(false);
    }

    /// Whether any rotor is flagged.
    pub fn any(&self) -> bool {
        self.failed.contains(&true)
    }

    /// The failed motors' 1-based numbers, ascending. Does not allocate.
    pub fn failed_motors(&self) -> impl Iterator<Item = usize> + '_ {
        self.failed
            .iter()
            .enumerate()
            .filter(|(_, failed)| **failed)
            .map(|(index, _)| index + 1)
    }

    /// Bit `i - 1` set for every failed motor `i`. Exact because `len() <= MAX_ROTORS`.
    pub fn mask_bits(&self) -> u64 {
        self.failed_motors()
            .fold(0u64, |mask, motor| mask | (1u64 << (motor - 1)))
    }

    /// One entry per rotor, motor 1 first: the form `Effectiveness::faulted` takes.
    pub fn as_slice(&self) -> &[bool] {
        &self.failed
    }
}

impl TryFrom<Vec<bool>> for FaultFlags {
    type Error = DetectorError;

    fn try_from(failed: Vec<bool>) -> Result<Self, Self::Error> {
        let mut flags = FaultFlags::healthy(failed.len())?;
        flags.failed = failed;
        Ok(flags)
    }
}

impl From<FaultFlags> for Vec<bool> {
    fn from(flags: FaultFlags) -> Self {
        flags.failed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mask_bits_put_motor_i_at_bit_i_minus_one() {
        let mut flags = FaultFlags::healthy(12).unwrap();
        assert_eq!(flags.mask_bits(), 0);
        assert!(!flags.any());
        flags.set_failed(1).unwrap();
        flags.set_failed(12).unwrap();
        assert_eq!(flags.mask_bits(), 0b1000_0000_0001);
        assert_eq!(flags.failed_motors().collect::<Vec<_>>(), vec![1, 12]);
        assert!(flags.is_failed(12) && !flags.is_failed(2) && !flags.is_failed(13));
        assert!(!flags.is_failed(0));
        flags.clear();
        assert_eq!(flags.mask_bits(), 0);
    }

    #[test]
    fn out_of_range_motors_and_sizes_are_errors() {
        let mut flags = FaultFlags::healthy(4).unwrap();
        assert!(matches!(
            flags.set_failed(0),
            Err(DetectorError::MotorOutOfRange { motor: 0, .. })
        ));
        assert!(matches!(
            flags.set_failed(5),
            Err(DetectorError::MotorOutOfRange { motor: 5, .. })
        ));
        assert_eq!(flags.mask_bits(), 0);
        assert!(FaultFlags::healthy(0).is_err());
        assert!(FaultFlags::healthy(MAX_ROTORS + 1).is_err());
        let mut widest = FaultFlags::healthy(MAX_ROTORS).unwrap();
        widest.set_failed(MAX_ROTORS).unwrap();
        assert_eq!(widest.mask_bits(), 1u64 << (MAX_ROTORS - 1));
    }

    #[test]
    fn serde_round_trips_and_rejects_bad_lengths() {
        let mut flags = FaultFlags::healthy(3).unwrap();
        flags.set_failed(2).unwrap();
        let json = serde_json::to_string(&flags).unwrap();
        assert_eq!(json, "[false,true,false]");
        assert_eq!(serde_json::from_str::<FaultFlags>(&json).unwrap(), flags);
        assert!(serde_json::from_str::<FaultFlags>("[]").is_err());
        let too_many = serde_json::to_string(&vec![false; MAX_ROTORS + 1]).unwrap();
        assert!(serde_json::from_str::<FaultFlags>(&too_many).is_err());
    }
}
