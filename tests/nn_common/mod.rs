//! Helpers shared by the `nn_*` integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The reference fixtures: `../shared` next to the repository root (main checkout), or two
/// levels up (a worktree under a sibling folder).
pub fn fixtures() -> PathBuf {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    for up in ["..", "../.."] {
        let p = root.join(up).join("shared/fixtures/orion-reference");
        if p.is_dir() {
            return p;
        }
    }
    panic!("shared/fixtures/orion-reference not found next to {}", root.display());
}

/// The ORION map pairs in `../shared/data/orion-maps` (main checkout or a worktree).
pub fn orion_maps() -> PathBuf {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    for up in ["..", "../.."] {
        let p = root.join(up).join("shared/data/orion-maps");
        if p.is_dir() {
            return p;
        }
    }
    panic!("shared/data/orion-maps not found next to {}", root.display());
}
