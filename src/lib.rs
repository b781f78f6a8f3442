//! orion-sim: a physics-backed, continuous-space 2D simulator for cooperative multi-robot
//! navigation in warehouses whose prior map is out of date, with the ORION pipeline.
//!
//! See ARCHITECTURE.md for the bird's-eye view and the codemap.

pub mod cli;
pub mod control;
pub mod episode;
pub mod error;
pub mod graph;
pub mod limits;
pub mod map;
pub mod mapf;
pub mod mapping;
pub mod metrics;
pub mod nn;
pub mod observe;
pub mod physics;
pub mod planner;
pub mod record;
pub mod robot;
pub mod scenario;
pub mod sensor;
pub mod train;
pub mod validate;
pub mod viz;
pub mod world;

/// Keeps freed memory in the process instead of unmapping it: glibc serves allocations above
/// its mmap threshold (128 KiB by default) with fresh pages that the kernel must zero on every
/// touch, and the network's per-op tensors are of that size. Measured on `bench train`: the
/// inference forward 40 → 24 ms, a training step 190 → 150 ms per sample. No effect on results.
pub fn tune_allocator() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets allocator parameters; it is called before any thread starts.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 256 << 20);
    }
}
