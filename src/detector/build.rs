//! Construction: checking that a model set fits the vehicle, and loading one from a directory.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use rotorfdi_lstm::{Model, ModelMeta, ModelRole};
use rotorfdi_residual::{Window, WindowSpec};
use rotorfdi_sim::Partition;

use super::cascade::Detector;
use super::config::DetectorConfig;
use super::error::DetectorError;
use super::flags::FaultFlags;
use super::stages::{LocatorMember, LocatorStage, RegionStage};

/// File name of the region model in a model directory.
pub const REGION_FILE: &str = "region.safetensors";

/// File name of region `number`'s locator in a model directory: `locator-r{number}.safetensors`.
pub fn locator_file_name(number: usize) -> String {
    format!("locator-r{number}.safetensors")
}

/// File name of member `member` (2, 3, …) of region `number`'s locator ensemble:
/// `locator-r{number}-{member}.safetensors`; [`locator_file_name`] is member 1.
pub fn locator_member_file_name(number: usize, member: usize) -> String {
    if member <= 1 {
        return locator_file_name(number);
    }
    format!("locator-r{number}-{member}.safetensors")
}

/// The region number and member (1 for the plain locator file) in a locator file name, if
/// `name` is one. `Some((region, 0 or 1))` for a `-0` / `-1` suffix, which no file may carry.
fn locator_file_of(name: &str) -> Option<(usize, usize)> {
    let stem = name
        .strip_prefix("locator-r")?
        .strip_suffix(".safetensors")?;
    let number = |digits: &str| {
        (!digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit()))
            .then(|| digits.parse().ok())
            .flatten()
    };
    match stem.split_once('-') {
        None => Some((number(stem)?, 1)),
        Some((region, member)) => Some((number(region)?, number(member)?)),
    }
}

/// Where a model came from, for error messages.
#[derive(Debug, Clone)]
enum Origin {
    /// Passed to [`Detector::new`] at this position (locators) or as the region model.
    Given(usize),
    File(PathBuf),
}

impl Origin {
    fn region_label(&self) -> String {
        match self {
            Origin::Given(_) => "region model".to_string(),
            Origin::File(path) => format!("region model {}", path.display()),
        }
    }

    /// `region` is the region the locator's metadata claims, once known.
    fn locator_label(&self, region: Option<u32>) -> String {
        match (self, region) {
            (Origin::File(path), _) => format!("locator model {}", path.display()),
            (Origin::Given(_), Some(region)) => format!("locator model for region {region}"),
            (Origin::Given(index), None) => format!("locator model #{index}"),
        }
    }
}

/// Relative tolerance for comparing grid rates: rates are written as decimal numbers by
/// training scripts and configuration files, so bit equality would be too strict.
const RATE_TOLERANCE: f64 = 1e-9;

pub(super) fn rates_match(a: f64, b: f64) -> bool {
    (a - b).abs() <= RATE_TOLERANCE * a.abs().max(b.abs())
}

impl Detector {
    /// Builds a detector from a region model and one locator per partition region (in any
    /// order), checking that they fit the vehicle: roles, airframe name, rotor count, grid
    /// rate, the region model's classes (exactly one "no fault", each partition region exactly
    /// once), each locator's classes (exactly its region's motors), and that every window
    /// specification is usable. Every buffer the detector will use is allocated here.
    pub fn new(
        region: Model,
        locators: Vec<Model>,
        partition: &Partition,
        airframe_name: &str,
        config: DetectorConfig,
    ) -> Result<Detector, DetectorError> {
        let locators = locators
            .into_iter()
            .enumerate()
            .map(|(index, model)| vec![(model, Origin::Given(index))])
            .collect();
        build(
            (region, Origin::Given(0)),
            locators,
            partition,
            airframe_name,
            config,
        )
    }

    /// Loads [`REGION_FILE`] and, for every partition region `N`, `locator-rN.safetensors`
    /// ([`locator_file_name`]) from `dir`, with any further members of an ensemble for that
    /// region, `locator-rN-2.safetensors`, `-3`, … ([`locator_member_file_name`], see
    /// [`Detector::with_locator_ensembles`]), then validates like [`Detector::new`]. Errors name
    /// the file: a missing or unreadable one, a locator file whose metadata claims another
    /// region, a locator file for a region the partition does not have, or a member numbered 0
    /// or 1. Other files are ignored.
    pub fn load_dir(
        dir: &Path,
        partition: &Partition,
        airframe_name: &str,
        config: DetectorConfig,
    ) -> Result<Detector, DetectorError> {
        let region_path = dir.join(REGION_FILE);
        let region = Model::from_file(&region_path)?;
        let members = member_files(dir, partition)?;
        let mut locators = Vec::with_capacity(partition.regions.len());
        for part in &partition.regions {
            let path = dir.join(locator_file_name(part.number));
            if !path.is_file() {
                return Err(DetectorError::MissingLocatorFile {
                    region: part.number,
                    name: part.name,
                    path,
                });
            }
            let mut group = vec![load_locator(path, part.number)?];
            for path in members.get(&part.number).into_iter().flatten() {
                group.push(load_locator(path.clone(), part.number)?);
            }
            locators.push(group);
        }
        build(
            (region, Origin::File(region_path)),
            locators,
            partition,
            airframe_name,
            config,
        )
    }

    /// Like [`Detector::new`], but each inner list is one region's locator: a single model, or
    /// an ensemble whose members (same region, classes, features and window length, trained
    /// apart) the detector runs side by side and averages.
    pub fn with_locator_ensembles(
        region: Model,
        locators: Vec<Vec<Model>>,
        partition: &Partition,
        airframe_name: &str,
        config: DetectorConfig,
    ) -> Result<Detector, DetectorError> {
        let mut index = 0;
        let groups = locators
            .into_iter()
            .map(|group| {
                group
                    .into_iter()
                    .map(|model| {
                        index += 1;
                        (model, Origin::Given(index - 1))
                    })
                    .collect()
            })
            .collect();
        build(
            (region, Origin::Given(0)),
            groups,
            partition,
            airframe_name,
            config,
        )
    }
}

/// Loads a locator file and checks that its metadata claims the region its name says.
fn load_locator(path: PathBuf, number: usize) -> Result<(Model, Origin), DetectorError> {
    let model = Model::from_file(&path)?;
    let expected = ModelRole::Locator {
        region: u32::try_from(number).unwrap_or(u32::MAX),
    };
    if model.meta().role != expected {
        return Err(DetectorError::WrongRole {
            model: Origin::File(path).locator_label(None),
            expected: format!("{expected:?}"),
            found: model.meta().role.clone(),
        });
    }
    Ok((model, Origin::File(path)))
}

/// The ensemble member files (`locator-rN-K.safetensors`, K ≥ 2) in `dir` per region, in
/// member order. Refuses a locator file for a region the partition does not have and a member
/// numbered 0 or 1; other files are ignored.
fn member_files(
    dir: &Path,
    partition: &Partition,
) -> Result<BTreeMap<usize, Vec<PathBuf>>, DetectorError> {
    let read_dir = |source| DetectorError::ReadDir {
        path: dir.to_path_buf(),
        source,
    };
    let mut found: BTreeMap<usize, Vec<(usize, PathBuf)>> = BTreeMap::new();
    for entry in std::fs::read_dir(dir).map_err(read_dir)? {
        let entry = entry.map_err(read_dir)?;
        let name = entry.file_name();
        let Some((number, member)) = name.to_str().and_then(locator_file_of) else {
            continue;
        };
        if !partition.regions.iter().any(|r| r.number == number) {
            return Err(DetectorError::UnexpectedFile {
                path: entry.path(),
                region: number,
            });
        }
        // `locator-rN-0` / `-1` would shadow or duplicate the plain file.
        let numbered = name
            .to_str()
            .and_then(|n| n.strip_prefix("locator-r"))
            .is_some_and(|rest| rest.contains('-'));
        match member {
            0 | 1 if numbered => return Err(DetectorError::MemberNumber { path: entry.path() }),
            0 | 1 => {}
            _ => found
                .entry(number)
                .or_default()
                .push((member, entry.path())),
        }
    }
    Ok(found
        .into_iter()
        .map(|(number, mut members)| {
            members.sort();
            (number, members.into_iter().map(|(_, path)| path).collect())
        })
        .collect())
}

fn build(
    (region_model, region_origin): (Model, Origin),
    locators: Vec<Vec<(Model, Origin)>>,
    partition: &Partition,
    airframe_name: &str,
    config: DetectorConfig,
) -> Result<Detector, DetectorError> {
    config.validate()?;
    let flags = check_partition(partition)?;

    let region_label = region_origin.region_label();
    let meta = region_model.meta();
    if meta.role != ModelRole::Region {
        return Err(DetectorError::WrongRole {
            model: region_label,
            expected: format!("{:?}", ModelRole::Region),
            found: meta.role.clone(),
        });
    }
    check_vehicle(meta, &region_label, partition, airframe_name)?;
    let class_regions = region_classes(meta, &region_label, partition)?;
    let rate_hz = meta.rate_hz;
    let region_window = window_for(meta, &region_label)?;
    let mut region = RegionStage::new(region_model, region_window, class_regions);
    region.configure(&config);

    let mut slots: Vec<Option<LocatorStage>> = partition.regions.iter().map(|_| None).collect();
    for group in locators {
        let Some((index, stage)) = locator_stage(group, partition, airframe_name, rate_hz, &slots)?
        else {
            continue;
        };
        if let Some(slot) = slots.get_mut(index) {
            *slot = Some(stage);
        }
    }
    let mut stages = Vec::with_capacity(slots.len());
    for (slot, part) in slots.into_iter().zip(&partition.regions) {
        let stage = slot.ok_or_else(|| DetectorError::MissingLocator {
            region: part.number,
            name: part.name,
            motors: part.motors.clone(),
        })?;
        stages.push(stage);
    }
    Ok(Detector::assemble(
        config,
        partition.clone(),
        airframe_name.to_string(),
        rate_hz,
        region,
        stages,
        flags,
    ))
}

/// Checks one region's locator (a single model or an ensemble's members, first member first)
/// and builds its stage: the index of its region in the partition and the stage, `None` for
/// an empty group. `slots` rejects a second locator for a region already filled.
fn locator_stage(
    group: Vec<(Model, Origin)>,
    partition: &Partition,
    airframe_name: &str,
    rate_hz: f64,
    slots: &[Option<LocatorStage>],
) -> Result<Option<(usize, LocatorStage)>, DetectorError> {
    let mut members = Vec::with_capacity(group.len());
    let mut first: Option<(u32, usize, Vec<Option<usize>>)> = None;
    for (model, origin) in group {
        let meta = model.meta();
        let ModelRole::Locator { region: claimed } = meta.role else {
            return Err(DetectorError::WrongRole {
                model: origin.locator_label(None),
                expected: "Locator { region: .. }".to_string(),
                found: meta.role.clone(),
            });
        };
        let label = origin.locator_label(Some(claimed));
        check_vehicle(meta, &label, partition, airframe_name)?;
        if !rates_match(meta.rate_hz, rate_hz) {
            return Err(DetectorError::RateMismatch {
                model: label,
                found_hz: meta.rate_hz,
                reference: "the region model".to_string(),
                expected_hz: rate_hz,
            });
        }
        let window = window_for(meta, &label)?;
        match &first {
            None => {
                let Some(index) = partition
                    .regions
                    .iter()
                    .position(|r| u32::try_from(r.number).is_ok_and(|n| n == claimed))
                else {
                    return Err(DetectorError::UnexpectedLocator {
                        model: label,
                        region: claimed,
                    });
                };
                if slots.get(index).is_some_and(Option::is_some) {
                    return Err(DetectorError::DuplicateLocator {
                        model: label,
                        region: claimed,
                    });
                }
                let part = &partition.regions[index];
                let class_motors = locator_classes(meta, &label, part.number, &part.motors)?;
                first = Some((claimed, index, class_motors));
            }
            Some((region, _, _)) => {
                // `first` is set together with pushing the first member.
                let Some(lead) = members.first().map(|m: &LocatorMember| m.model.meta()) else {
                    continue;
                };
                let differs = if claimed != *region {
                    Some(format!("region ({claimed})"))
                } else if meta.class_targets != lead.class_targets {
                    Some(format!("classes ({:?})", meta.class_targets))
                } else if meta.features != lead.features {
                    Some(format!("features ({:?})", meta.features))
                } else if meta.window != lead.window {
                    Some(format!("window length ({})", meta.window))
                } else {
                    None
                };
                if let Some(what) = differs {
                    return Err(DetectorError::EnsembleMismatch {
                        model: label,
                        region: *region,
                        what,
                    });
                }
            }
        }
        members.push(LocatorMember { model, window });
    }
    Ok(first.map(|(_, index, class_motors)| (index, LocatorStage::new(members, class_motors))))
}

/// A partition must number its regions uniquely and place every rotor in exactly one region.
fn check_partition(partition: &Partition) -> Result<FaultFlags, DetectorError> {
    let flags = FaultFlags::healthy(partition.rotor_count)?;
    let fail = |reason: String| Err(DetectorError::InvalidPartition { reason });
    if partition.regions.is_empty() {
        return fail("no regions".into());
    }
    let mut numbers = BTreeSet::new();
    let mut placed = vec![false; partition.rotor_count];
    for region in &partition.regions {
        if region.number == 0 || !numbers.insert(region.number) {
            return fail(format!(
                "region number {} is 0 or used twice",
                region.number
            ));
        }
        if region.motors.is_empty() {
            return fail(format!("region {} has no motors", region.number));
        }
        for &motor in &region.motors {
            let Some(slot) = motor.checked_sub(1).and_then(|i| placed.get_mut(i)) else {
                return fail(format!(
                    "region {} lists motor {motor}, outside 1..={}",
                    region.number, partition.rotor_count
                ));
            };
            if *slot {
                return fail(format!("motor {motor} is in two regions"));
            }
            *slot = true;
        }
    }
    if let Some(index) = placed.iter().position(|placed| !placed) {
        return fail(format!("motor {} is in no region", index + 1));
    }
    Ok(flags)
}

fn check_vehicle(
    meta: &ModelMeta,
    label: &str,
    partition: &Partition,
    airframe_name: &str,
) -> Result<(), DetectorError> {
    if meta.airframe != airframe_name {
        return Err(DetectorError::AirframeMismatch {
            model: label.to_string(),
            expected: airframe_name.to_string(),
            found: meta.airframe.clone(),
        });
    }
    if meta.rotor_count != partition.rotor_count {
        return Err(DetectorError::RotorCountMismatch {
            model: label.to_string(),
            expected: partition.rotor_count,
            found: meta.rotor_count,
        });
    }
    Ok(())
}

/// Per class, the index into `partition.regions` it stands for (`None` = no fault).
fn region_classes(
    meta: &ModelMeta,
    label: &str,
    partition: &Partition,
) -> Result<Vec<Option<usize>>, DetectorError> {
    let no_fault = meta.class_targets.iter().filter(|t| t.is_none()).count();
    if no_fault != 1 {
        return Err(DetectorError::NoFaultClassCount {
            model: label.to_string(),
            found: no_fault,
        });
    }
    let mut class_regions = Vec::with_capacity(meta.class_targets.len());
    for (target, class_label) in meta.class_targets.iter().zip(&meta.labels) {
        let index = match *target {
            None => None,
            Some(number) => {
                let index = partition
                    .regions
                    .iter()
                    .position(|r| u32::try_from(r.number).is_ok_and(|n| n == number))
                    .ok_or_else(|| DetectorError::RegionClassUnknown {
                        model: label.to_string(),
                        label: class_label.clone(),
                        region: number,
                    })?;
                Some(index)
            }
        };
        class_regions.push(index);
    }
    for (index, region) in partition.regions.iter().enumerate() {
        let found = class_regions.iter().filter(|c| **c == Some(index)).count();
        if found != 1 {
            return Err(DetectorError::RegionClassCount {
                model: label.to_string(),
                region: region.number,
                found,
            });
        }
    }
    Ok(class_regions)
}

/// Per class, the 1-based motor (`None` for a `no_fault` class); the motor targets must be
/// exactly the region's motors (the metadata already refuses a second `no_fault` class as a
/// duplicate target).
fn locator_classes(
    meta: &ModelMeta,
    label: &str,
    region: usize,
    motors: &[usize],
) -> Result<Vec<Option<usize>>, DetectorError> {
    let mismatch = || DetectorError::LocatorMotorsMismatch {
        model: label.to_string(),
        region,
        expected: motors.to_vec(),
        found: meta.class_targets.clone(),
    };
    let class_motors: Vec<Option<usize>> = meta
        .class_targets
        .iter()
        .map(|target| target.map(|m| usize::try_from(m).map_err(|_| mismatch())))
        .map(Option::transpose)
        .collect::<Result<_, _>>()?;
    let mut found: Vec<usize> = class_motors.iter().flatten().copied().collect();
    found.sort_unstable();
    let mut expected = motors.to_vec();
    expected.sort_unstable();
    if found != expected {
        return Err(mismatch());
    }
    Ok(class_motors)
}

fn window_for(meta: &ModelMeta, label: &str) -> Result<Window, DetectorError> {
    let wrap = |source| DetectorError::WindowSpec {
        model: label.to_string(),
        source,
    };
    let spec = WindowSpec::from_names(
        meta.window,
        &meta.features,
        meta.mean.clone(),
        meta.std.clone(),
    )
    .map_err(wrap)?;
    Window::new(spec).map_err(wrap)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locator_file_names_round_trip() {
        assert_eq!(locator_file_name(3), "locator-r3.safetensors");
        assert_eq!(locator_member_file_name(3, 1), "locator-r3.safetensors");
        assert_eq!(locator_member_file_name(3, 2), "locator-r3-2.safetensors");
        assert_eq!(locator_file_of("locator-r3.safetensors"), Some((3, 1)));
        assert_eq!(locator_file_of("locator-r12.safetensors"), Some((12, 1)));
        assert_eq!(locator_file_of("locator-r3-2.safetensors"), Some((3, 2)));
        assert_eq!(locator_file_of("locator-r3-10.safetensors"), Some((3, 10)));
        assert_eq!(locator_file_of("locator-r3-1.safetensors"), Some((3, 1)));
        assert_eq!(locator_file_of("locator-r3-0.safetensors"), Some((3, 0)));
        assert_eq!(locator_file_of("locator-r.safetensors"), None);
        assert_eq!(locator_file_of("locator-r3-.safetensors"), None);
        assert_eq!(locator_file_of("locator-r3-2-2.safetensors"), None);
        assert_eq!(locator_file_of("locator-r+1.safetensors"), None);
        assert_eq!(locator_file_of("locator-r3.safetensors.bak"), None);
        assert_eq!(locator_file_of(REGION_FILE), None);
    }

    #[test]
    fn rates_compare_with_relative_tolerance() {
        assert!(rates_match(50.0, 50.0));
        assert!(rates_match(50.0, 50.0 * (1.0 + 1e-12)));
        assert!(!rates_match(50.0, 50.1));
        assert!(!rates_match(50.0, f64::NAN));
    }
}
