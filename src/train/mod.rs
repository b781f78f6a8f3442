//! Training the ORION policy on CPU: the trainable network (same parameters and computation
//! as `nn::PolicyNet`), the privileged imitation expert, the DAgger stage, checkpoints.

mod adam;
mod config;
mod csr_attn;
mod expert;
mod net;
mod trainer;

pub use adam::Adam;
pub use config::{CheckpointConfig, DaggerConfig, EvalConfig, TrainConfig};
pub use csr_attn::{csr_attention, AttnPattern, CsrAttention};
pub use expert::{Expert, ExpertKind, MixPlanner, MixStats, OPTION_COOPERATE, OPTION_NAVIGATE};
pub use net::{forward, imitation_loss, log_softmax, policy_specs, rows, Batch, Forward, Params, Sample, SLOTS};
pub use trainer::{
    load_checkpoint, save_checkpoint, Budget, Record, TrainState, Trainer, CHECKPOINT, METRICS, POLICY, STATE,
};
