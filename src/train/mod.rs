//! Training the ORION policy on CPU: the trainable networks (same parameters and computation
//! as `nn::PolicyNet` and `nn::QNet`), the privileged imitation expert, the DAgger stage, the
//! option-critic (SAC) stage with its privileged critic state and rewards, checkpoints.

mod adam;
mod config;
mod critic;
mod csr_attn;
mod expert;
mod net;
mod qnet;
mod reward;
mod sac;
mod trainer;

pub use adam::Adam;
pub use config::{CheckpointConfig, DaggerConfig, EvalConfig, SacConfig, Stage, TrainConfig};
pub use critic::{CriticGraph, CriticState};
pub use csr_attn::{csr_attention, AttnPattern, CsrAttention};
pub use expert::{Expert, ExpertKind, MixPlanner, MixStats, OPTION_COOPERATE, OPTION_NAVIGATE};
pub use net::{
    forward, forward_own_option, imitation_loss, log_softmax, policy_specs, rows, Batch, Forward, Params, Sample, SLOTS,
};
pub use qnet::{q_encode, q_head, qnet_init, QBatch};
pub use reward::{reward, RewardTerms, RewardTracker, StepFacts};
pub use sac::{
    load_learner, rollout, rollout_ablated, save_learner, termination_loss, Learner, RolloutOut, SacRunState, SacState,
    SacTrainer, Transition, UpdateStats, REPLAY, SAC_CHECKPOINT,
};
pub use trainer::{
    load_checkpoint, save_checkpoint, Budget, Record, TrainState, Trainer, CHECKPOINT, METRICS, POLICY, STATE,
};
