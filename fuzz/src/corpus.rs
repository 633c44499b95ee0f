//! Where seeds come from: the committed corpus, and real logs from `shared/` at run time.
//!
//! Only files whose licence lets us redistribute them are committed (see `corpus/SOURCES.md`);
//! the others are read from `../shared/data/real` when that folder exists, and skipped with a
//! printed reason when it does not. Real logs are large next to a fuzz input, so each is cut
//! to a prefix ending at a record boundary: the headers, formats and first records are where
//! the parsing decisions are made, and a smaller input means many more executions.

use std::path::{Path, PathBuf};

use crate::targets::Target;

/// Real logs longer than this are cut to a prefix of at most this length at run time.
pub const SHARED_PREFIX_LEN: usize = 192 * 1024;

/// Why a seed source could not be used.
#[derive(Debug, thiserror::Error)]
pub enum CorpusError {
    /// A corpus folder or file could not be read.
    #[error("cannot read {path}")]
    Read {
        /// The folder or file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

/// A seed: its name (file name) and bytes.
pub type Seed = (String, Vec<u8>);

/// The fuzz crate's own folder (`fuzz/`), where `corpus/` and `crashes/` live.
pub fn crate_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `fuzz/corpus/<target>/`.
pub fn corpus_dir(target: Target) -> PathBuf {
    crate_dir().join("corpus").join(target.name())
}

/// `shared/data/real` beside the checkout.
pub fn shared_real_dir() -> PathBuf {
    crate_dir().join("../../shared/data/real")
}

/// Every file in `dir`, sorted by name (so campaigns are reproducible); `.md` notes skipped.
pub fn load_dir(dir: &Path) -> Result<Vec<Seed>, CorpusError> {
    let read_error = |source| CorpusError::Read {
        path: dir.to_path_buf(),
        source,
    };
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(read_error)?
        .filter_map(|entry| entry.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.extension().is_none_or(|x| x != "md"))
        .collect();
    paths.sort();
    paths
        .into_iter()
        .map(|path| {
            let bytes = std::fs::read(&path).map_err(|source| CorpusError::Read {
                path: path.clone(),
                source,
            })?;
            let name = path
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
            Ok((name, bytes))
        })
        .collect()
}

/// Real logs of `shared/data/real` used at run time only, per target: files we may not
/// redistribute (no licence file, GPL, MPL) or that are too large to commit.
pub fn shared_files(target: Target) -> &'static [&'static str] {
    match target {
        Target::Tlog => &[
            "uavlogviewer/vtol.tlog",
            "tlog_misc/jschall_magfit_scaling_test.tlog",
            "tlog_misc/ahmadkhanfar_TLOG_test.tlog",
            "tlog_misc/GadzAero_ros2_DUAV_mav.tlog",
        ],
        Target::Ulog => &[
            "pyulog/sample.ulg",
            "pyulog/sample_px4_events.ulg",
            "pyulog/sample_log_small.ulg",
            "pyulog/sample_logging_tagged_and_default_params.ulg",
            "roboto_px4_actions/test.ulg",
            "rflymad_lerlis/TestCase_1_1000000000.ulg",
            "rflymad_lerlis/TestCase_4_2000000003.ulg",
        ],
        _ => &[],
    }
}

/// The run-time seeds of `target` from `shared/`, each cut to a record-boundary prefix of at
/// most [`SHARED_PREFIX_LEN`]. Returns the seeds and a note per file or folder left out.
pub fn shared_seeds(target: Target) -> (Vec<Seed>, Vec<String>) {
    let dir = shared_real_dir();
    let files = shared_files(target);
    if files.is_empty() {
        return (Vec::new(), Vec::new());
    }
    if !dir.is_dir() {
        return (
            Vec::new(),
            vec![format!(
                "skipping real {} seeds: {} is absent",
                target.name(),
                dir.display()
            )],
        );
    }
    let mut seeds = Vec::new();
    let mut notes = Vec::new();
    for file in files {
        let path = dir.join(file);
        match std::fs::read(&path) {
            Ok(bytes) => {
                let cut = prefix_len(target, &bytes);
                seeds.push((format!("shared:{file}"), bytes[..cut].to_vec()));
            }
            Err(e) => notes.push(format!("skipping {}: {e}", path.display())),
        }
    }
    (seeds, notes)
}

/// The longest record-boundary prefix of at most [`SHARED_PREFIX_LEN`] bytes.
fn prefix_len(target: Target, bytes: &[u8]) -> usize {
    if bytes.len() <= SHARED_PREFIX_LEN {
        return bytes.len();
    }
    target
        .framing()
        .boundaries(&bytes[..SHARED_PREFIX_LEN])
        .iter()
        .map(|b| b.offset)
        .filter(|&offset| offset <= SHARED_PREFIX_LEN)
        .max()
        .unwrap_or(SHARED_PREFIX_LEN)
}

/// Committed seeds plus the run-time ones; notes say what was skipped and why.
pub fn all_seeds(target: Target) -> Result<(Vec<Seed>, Vec<String>), CorpusError> {
    let mut seeds = load_dir(&corpus_dir(target))?;
    let (shared, notes) = shared_seeds(target);
    seeds.extend(shared);
    Ok((seeds, notes))
}
