//! Helpers shared by subcommands: map-pair discovery and seeds.

use crate::error::{InputError, InputResult};
use std::path::{Path, PathBuf};

/// The prior/truth pairs of two folders (same file name), sorted lexicographically as the
/// reference lists them, optionally restricted to the given stems.
pub fn map_pairs(prior_dir: &Path, truth_dir: &Path, only: Option<&[String]>) -> InputResult<Vec<(PathBuf, PathBuf)>> {
    let list = |d: &Path| -> InputResult<Vec<String>> {
        let rd = std::fs::read_dir(d).map_err(|e| InputError::new(d, format!("cannot read folder: {e}")))?;
        let mut v: Vec<String> = rd
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.to_ascii_lowercase().ends_with(".png"))
            .collect();
        v.sort();
        Ok(v)
    };
    let priors = list(prior_dir)?;
    if priors.is_empty() {
        return Err(InputError::new(prior_dir, "no .png map files in this folder"));
    }
    let truths = list(truth_dir)?;
    let mut out = Vec::new();
    for name in &priors {
        let stem = name.rsplit_once('.').map(|s| s.0).unwrap_or(name);
        if let Some(only) = only {
            if !only.iter().any(|s| s == stem) {
                continue;
            }
        }
        if !truths.contains(name) {
            return Err(InputError::new(truth_dir, format!("no ground-truth map `{name}` for the prior of that name")));
        }
        out.push((prior_dir.join(name), truth_dir.join(name)));
    }
    if let Some(only) = only {
        for s in only {
            if !out.iter().any(|(p, _)| p.file_stem().is_some_and(|f| f.to_string_lossy() == *s)) {
                return Err(InputError::new(prior_dir, format!("--maps: no map `{s}.png` in this folder")));
            }
        }
    }
    Ok(out)
}

/// A per-episode seed that depends on the base seed and the map name only (not on threads).
pub fn episode_seed(base: u64, name: &str) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in name.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h ^ base
}
