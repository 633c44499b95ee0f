//! The weights folder: which file holds which model, and loading a whole set from it.
//!
//! `region.safetensors` is the region model and `locator-rN.safetensors` region N's locator.
//! Either may be the first member of an ensemble whose further members sit beside it,
//! numbered from 2: `region-2.safetensors`, `region-3.safetensors`, … and
//! `locator-rN-2.safetensors`, … A file for a region the partition does not have, or a member
//! numbered 0 or 1 (which would shadow the plain file), is refused with its path; other files
//! are ignored.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rotorfdi_lstm::{Model, ModelRole};
use rotorfdi_sim::Partition;

use super::build::{Origin, build};
use super::cascade::Detector;
use super::config::DetectorConfig;
use super::error::DetectorError;

/// File name of the region model in a model directory.
pub const REGION_FILE: &str = "region.safetensors";

/// File name of member `member` (2, 3, …) of the region-model ensemble:
/// `region-{member}.safetensors`; [`REGION_FILE`] is member 1.
pub fn region_member_file_name(member: usize) -> String {
    if member <= 1 {
        return REGION_FILE.to_string();
    }
    format!("region-{member}.safetensors")
}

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

/// A model file of the weights folder, by its name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ModelFile {
    /// `region.safetensors` (member 1) or `region-K.safetensors`.
    Region { member: usize },
    /// `locator-rN.safetensors` (member 1) or `locator-rN-K.safetensors`.
    Locator { region: usize, member: usize },
}

fn decimal(digits: &str) -> Option<usize> {
    (!digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit()))
        .then(|| digits.parse().ok())
        .flatten()
}

/// What `name` is, if a model file; a `-K` suffix is returned as written (0 and 1 included,
/// for the caller to refuse), a plain name as member 1.
fn model_file_of(name: &str) -> Option<(ModelFile, bool)> {
    let stem = name.strip_suffix(".safetensors")?;
    if stem == "region" {
        return Some((ModelFile::Region { member: 1 }, false));
    }
    if let Some(member) = stem.strip_prefix("region-") {
        let member = decimal(member)?;
        return Some((ModelFile::Region { member }, true));
    }
    let rest = stem.strip_prefix("locator-r")?;
    Some(match rest.split_once('-') {
        None => (
            ModelFile::Locator {
                region: decimal(rest)?,
                member: 1,
            },
            false,
        ),
        Some((region, member)) => (
            ModelFile::Locator {
                region: decimal(region)?,
                member: decimal(member)?,
            },
            true,
        ),
    })
}

/// The further members (K ≥ 2) in `dir`, in member order: the region model's, and per
/// locator region number.
#[derive(Debug, Default)]
struct Members {
    region: Vec<PathBuf>,
    locators: BTreeMap<usize, Vec<PathBuf>>,
}

fn member_files(dir: &Path, partition: &Partition) -> Result<Members, DetectorError> {
    let read_dir = |source| DetectorError::ReadDir {
        path: dir.to_path_buf(),
        source,
    };
    let mut region = Vec::new();
    let mut locators: BTreeMap<usize, Vec<(usize, PathBuf)>> = BTreeMap::new();
    for entry in std::fs::read_dir(dir).map_err(read_dir)? {
        let entry = entry.map_err(read_dir)?;
        let Some((file, numbered)) = entry.file_name().to_str().and_then(model_file_of) else {
            continue;
        };
        let (ModelFile::Region { member } | ModelFile::Locator { member, .. }) = file;
        if let ModelFile::Locator { region: number, .. } = file
            && !partition.regions.iter().any(|r| r.number == number)
        {
            return Err(DetectorError::UnexpectedFile {
                path: entry.path(),
                region: number,
            });
        }
        match (file, member) {
            (_, 0 | 1) if numbered => {
                return Err(DetectorError::MemberNumber { path: entry.path() });
            }
            (_, 0 | 1) => {}
            (ModelFile::Region { .. }, _) => region.push((member, entry.path())),
            (ModelFile::Locator { region: number, .. }, _) => locators
                .entry(number)
                .or_default()
                .push((member, entry.path())),
        }
    }
    let in_order = |mut members: Vec<(usize, PathBuf)>| {
        members.sort();
        members.into_iter().map(|(_, path)| path).collect()
    };
    Ok(Members {
        region: in_order(region),
        locators: locators
            .into_iter()
            .map(|(number, members)| (number, in_order(members)))
            .collect(),
    })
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

impl Detector {
    /// Loads [`REGION_FILE`] and, for every partition region `N`, `locator-rN.safetensors`
    /// ([`locator_file_name`]) from `dir`, with the further members of any ensemble
    /// (`region-2.safetensors`, `locator-rN-2.safetensors`, …, see the module documentation
    /// and [`Detector::with_ensembles`]), then validates like [`Detector::new`]. Errors name
    /// the file: a missing or unreadable one, a locator file whose metadata claims another
    /// region, a locator file for a region the partition does not have, or a member numbered
    /// 0 or 1. Other files are ignored.
    pub fn load_dir(
        dir: &Path,
        partition: &Partition,
        airframe_name: &str,
        config: DetectorConfig,
    ) -> Result<Detector, DetectorError> {
        let members = member_files(dir, partition)?;
        let region_path = dir.join(REGION_FILE);
        let mut region = vec![(Model::from_file(&region_path)?, Origin::File(region_path))];
        for path in members.region {
            region.push((Model::from_file(&path)?, Origin::File(path)));
        }
        let mut locators = Vec::with_capacity(partition.regions.len());
        for part in &partition.regions {
            let path = dir.join(locator_file_name(part.number));
            if !path.is_file() && part.motors.len() == 1 {
                // One rotor in the region: confirming the region names it; no model to load.
                continue;
            }
            if !path.is_file() {
                return Err(DetectorError::MissingLocatorFile {
                    region: part.number,
                    name: part.name,
                    path,
                });
            }
            let mut group = vec![load_locator(path, part.number)?];
            for path in members.locators.get(&part.number).into_iter().flatten() {
                group.push(load_locator(path.clone(), part.number)?);
            }
            locators.push(group);
        }
        build(region, locators, partition, airframe_name, config)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn model_file_names_round_trip() {
        let locator = |region, member| ModelFile::Locator { region, member };
        assert_eq!(locator_file_name(3), "locator-r3.safetensors");
        assert_eq!(locator_member_file_name(3, 1), "locator-r3.safetensors");
        assert_eq!(locator_member_file_name(3, 2), "locator-r3-2.safetensors");
        assert_eq!(region_member_file_name(1), REGION_FILE);
        assert_eq!(region_member_file_name(2), "region-2.safetensors");
        let of = |name: &str| model_file_of(name).map(|(file, _)| file);
        assert_eq!(of(REGION_FILE), Some(ModelFile::Region { member: 1 }));
        assert_eq!(
            of("region-2.safetensors"),
            Some(ModelFile::Region { member: 2 })
        );
        assert_eq!(
            model_file_of("region-1.safetensors").map(|f| f.1),
            Some(true)
        );
        assert_eq!(of("region-.safetensors"), None);
        assert_eq!(of("region2.safetensors"), None);
        assert_eq!(of("locator-r3.safetensors"), Some(locator(3, 1)));
        assert_eq!(of("locator-r12.safetensors"), Some(locator(12, 1)));
        assert_eq!(of("locator-r3-2.safetensors"), Some(locator(3, 2)));
        assert_eq!(of("locator-r3-10.safetensors"), Some(locator(3, 10)));
        assert_eq!(
            model_file_of("locator-r3-1.safetensors").map(|f| f.1),
            Some(true)
        );
        assert_eq!(
            model_file_of("locator-r3.safetensors").map(|f| f.1),
            Some(false)
        );
        assert_eq!(of("locator-r.safetensors"), None);
        assert_eq!(of("locator-r3-.safetensors"), None);
        assert_eq!(of("locator-r3-2-2.safetensors"), None);
        assert_eq!(of("locator-r+1.safetensors"), None);
        assert_eq!(of("locator-r3.safetensors.bak"), None);
        assert_eq!(of("model-card.json"), None);
    }
}
