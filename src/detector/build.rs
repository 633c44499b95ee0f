//! Construction: checking that a model set fits the vehicle and building the stages.

use std::collections::BTreeSet;
use std::path::PathBuf;

use rotorfdi_lstm::{Model, ModelMeta, ModelRole};
use rotorfdi_residual::{Window, WindowSpec};
use rotorfdi_sim::Partition;

use super::cascade::Detector;
use super::config::DetectorConfig;
use super::error::DetectorError;
use super::flags::FaultFlags;
use super::stages::{LocatorMember, LocatorStage, RegionMember, RegionStage};

/// Where a model came from, for error messages.
#[derive(Debug, Clone)]
pub(super) enum Origin {
    /// Passed to [`Detector::new`] at this position (locators) or as the region model.
    Given(usize),
    File(PathBuf),
}

impl Origin {
    pub(super) fn region_label(&self) -> String {
        match self {
            Origin::Given(_) => "region model".to_string(),
            Origin::File(path) => format!("region model {}", path.display()),
        }
    }

    /// `region` is the region the locator's metadata claims, once known.
    pub(super) fn locator_label(&self, region: Option<u32>) -> String {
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
            vec![(region, Origin::Given(0))],
            locators,
            partition,
            airframe_name,
            config,
        )
    }

    /// Like [`Detector::new`], but the region model and each region's locator may be
    /// ensembles: `regions` lists the region model's members, each inner list of `locators`
    /// one region's. Members of one ensemble (trained apart: other flights, other seeds) must
    /// agree with its first on role, classes, features and window length; the detector runs
    /// them side by side, each on its own window, and votes on the mean of their outputs.
    pub fn with_ensembles(
        regions: Vec<Model>,
        locators: Vec<Vec<Model>>,
        partition: &Partition,
        airframe_name: &str,
        config: DetectorConfig,
    ) -> Result<Detector, DetectorError> {
        let regions = regions
            .into_iter()
            .enumerate()
            .map(|(index, model)| (model, Origin::Given(index)))
            .collect();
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
        build(regions, groups, partition, airframe_name, config)
    }
}

pub(super) fn build(
    regions: Vec<(Model, Origin)>,
    locators: Vec<Vec<(Model, Origin)>>,
    partition: &Partition,
    airframe_name: &str,
    config: DetectorConfig,
) -> Result<Detector, DetectorError> {
    config.validate()?;
    let flags = check_partition(partition)?;
    let (mut region, rate_hz) = region_stage(regions, partition, airframe_name)?;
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
        let slot = match (slot, part.motors.as_slice()) {
            (None, &[motor]) => Some(LocatorStage::single(motor)),
            (slot, _) => slot,
        };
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

/// Checks the region model (a single model or an ensemble's members, first member first) and
/// builds its stage; returns it with the grid rate every other model must match.
fn region_stage(
    regions: Vec<(Model, Origin)>,
    partition: &Partition,
    airframe_name: &str,
) -> Result<(RegionStage, f64), DetectorError> {
    let mut members: Vec<RegionMember> = Vec::with_capacity(regions.len());
    let mut first: Option<(f64, Vec<Option<usize>>)> = None;
    for (model, origin) in regions {
        let label = origin.region_label();
        let meta = model.meta();
        if meta.role != ModelRole::Region {
            return Err(DetectorError::WrongRole {
                model: label,
                expected: format!("{:?}", ModelRole::Region),
                found: meta.role.clone(),
            });
        }
        check_vehicle(meta, &label, partition, airframe_name)?;
        let window = window_for(meta, &label)?;
        match (&first, members.first()) {
            (Some((rate_hz, _)), Some(lead)) => {
                if !rates_match(meta.rate_hz, *rate_hz) {
                    return Err(DetectorError::RateMismatch {
                        model: label,
                        found_hz: meta.rate_hz,
                        reference: "the first region model".to_string(),
                        expected_hz: *rate_hz,
                    });
                }
                if let Some(what) = member_difference(meta, lead.model.meta()) {
                    return Err(DetectorError::EnsembleMismatch {
                        model: label,
                        ensemble: "the region model".to_string(),
                        what,
                    });
                }
            }
            _ => first = Some((meta.rate_hz, region_classes(meta, &label, partition)?)),
        }
        members.push(RegionMember::new(model, window));
    }
    let Some((rate_hz, class_regions)) = first else {
        return Err(DetectorError::NoRegionModel);
    };
    Ok((RegionStage::new(members, class_regions), rate_hz))
}

/// What a further member of an ensemble changes from its first member, if anything that
/// averaging their outputs cannot allow: classes (in order), input features, window length.
fn member_difference(meta: &ModelMeta, lead: &ModelMeta) -> Option<String> {
    if meta.class_targets != lead.class_targets {
        Some(format!("classes ({:?})", meta.class_targets))
    } else if meta.features != lead.features {
        Some(format!("features ({:?})", meta.features))
    } else if meta.window != lead.window {
        Some(format!("window length ({})", meta.window))
    } else {
        None
    }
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
                } else {
                    member_difference(meta, lead)
                };
                if let Some(what) = differs {
                    return Err(DetectorError::EnsembleMismatch {
                        model: label,
                        ensemble: format!("region {region}'s locator"),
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
    fn rates_compare_with_relative_tolerance() {
        assert!(rates_match(50.0, 50.0));
        assert!(rates_match(50.0, 50.0 * (1.0 + 1e-12)));
        assert!(!rates_match(50.0, 50.1));
        assert!(!rates_match(50.0, f64::NAN));
    }
}
