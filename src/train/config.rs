//! The training configuration (TOML). Every field has a default; paths are relative to the
//! config file. Unknown fields are rejected, values are range-checked, and each problem is
//! reported as one line naming the file and the field.
//!
//! ```toml
//! seed = 1                    # every random draw derives from it
//! prior_dir = "../../../shared/data/orion-maps/maps_priori"   # training priors (img_K.png)
//! truth_dir = "../../../shared/data/orion-maps/maps_GT"       # training ground truths
//! agents = [3]                # team sizes, drawn uniformly per episode
//! held_out = 10               # the last N maps (by image number) are never trained on: curves
//! max_steps = 128             # episode step limit
//! stage = "dagger"            # "dagger" (imitation) or "sac" (option-critic fine-tuning)
//!
//! [ablation]                  # the paper's network ablations (src/planner/ablation.rs);
//! without_option = false      # evaluate the result with `eval --ablation …` alike
//! without_current = false
//! without_combined = false
//! # init = "W.safetensors"    # a fresh run starts from these policy weights (default: seeded init)
//!
//! [dagger]                    # imitation warm start
//! iterations = 60             # rollout + training rounds
//! episodes_per_iteration = 8  # rollouts per round, run in parallel
//! beta0 = 1.0                 # probability of executing the expert's move at round 0 …
//! beta_decay = 0.8            # … multiplied by this each round …
//! beta_min = 0.0              # … and never below this
//! sample = false              # learner moves: argmax (false) or a sample of its distribution
//! dataset_cap = 12000         # aggregated samples kept (oldest dropped first)
//! grad_steps = 30             # gradient steps per round
//! batch = 16                  # samples per gradient step
//! lr = 1e-4                   # Adam learning rate (1e-3 saturates the pointer: see Params::init)
//! lr_half_life = 0            # rounds per halving of the learning rate (0 = constant) …
//! lr_decay_from = 0           # … counted from this round …
//! lr_min = 1e-5               # … and never below this
//! ema = 0.0                   # per-step decay of a weight average (0 = off); when on, the
//!                             # average is the run's policy: rollouts, curves, policy.safetensors
//! clip = 100.0                # global gradient-norm clip
//! termination_weight = 0.05   # weight of the termination-head loss
//! expert = "truth"            # labels: "truth" (privileged ground-truth shortest paths) or
//!                             # "belief" (the optimistic planner's metric on the belief)
//!
//! [sac]                       # option-critic fine-tuning (stage = "sac"), §11.5's values
//! episodes = 60000            # episodes in all
//! episodes_per_round = 8      # rollouts per round, run in parallel; their transitions join
//!                             # the replay in order, then each episode's updates run
//! replay_size = 10000         # transitions kept (oldest dropped first)
//! min_replay = 5000           # no update before the replay holds this many
//! batch = 64                  # transitions per update, drawn without replacement
//! updates_per_episode = 4
//! lr = 1e-5                   # Adam: policy and both critics
//! alpha_lr = 1e-4             # Adam: log α
//! log_alpha_init = -2.0
//! gamma = 0.99
//! entropy_scale = 0.05        # target entropy = entropy_scale · ln 25
//! policy_clip = 100.0         # gradient-norm clips
//! critic_clip = 20000.0
//! target_every = 128          # updates between hard copies into the target critics
//! termination_weight = 0.05   # weight of the termination loss in the policy loss
//! critic_warmup = 0           # updates that train only the critics and α (0: the reference;
//!                             # fine-tuning a trained policy wants critics that know it first)
//!
//! [eval]                      # held-out curve
//! every = 5                   # rounds between evaluations (0 = never)
//! agents = 3
//!
//! [checkpoint]
//! every = 5                   # rounds between checkpoints (the last round always writes one)
//! ```

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::{InputError, InputResult};

/// "field `section.key` (line N): " for the TOML position of an error, when there is one.
fn locate(text: &str, span: Option<std::ops::Range<usize>>) -> String {
    let Some(span) = span else { return String::new() };
    let before = &text[..span.start.min(text.len())];
    let line_no = before.matches('\n').count() + 1;
    let line = text.lines().nth(line_no - 1).unwrap_or("");
    let section = before
        .lines()
        .rev()
        .find_map(|l| l.trim().strip_prefix('[').and_then(|r| r.strip_suffix(']')).map(str::to_owned));
    match line.split_once('=') {
        Some((k, _)) => {
            let k = k.trim();
            let full = match section {
                Some(sec) => format!("{sec}.{k}"),
                None => k.to_string(),
            };
            format!("field `{full}` (line {line_no}): ")
        }
        None => format!("line {line_no}: "),
    }
}

#[derive(Clone, Debug, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct DaggerConfig {
    pub iterations: usize,
    pub episodes_per_iteration: usize,
    pub beta0: f64,
    pub beta_decay: f64,
    pub beta_min: f64,
    pub sample: bool,
    pub dataset_cap: usize,
    pub grad_steps: usize,
    pub batch: usize,
    pub lr: f64,
    pub lr_half_life: usize,
    pub lr_decay_from: usize,
    pub lr_min: f64,
    pub ema: f64,
    pub clip: f64,
    pub termination_weight: f64,
    /// Which expert labels the rollouts: `truth` (privileged) or `belief`.
    pub expert: super::ExpertKind,
}

impl Default for DaggerConfig {
    fn default() -> Self {
        DaggerConfig {
            iterations: 60,
            episodes_per_iteration: 8,
            beta0: 1.0,
            beta_decay: 0.8,
            beta_min: 0.0,
            sample: false,
            dataset_cap: 12000,
            grad_steps: 30,
            batch: 16,
            lr: 1e-4,
            lr_half_life: 0,
            lr_decay_from: 0,
            lr_min: 1e-5,
            ema: 0.0,
            clip: 100.0,
            termination_weight: 0.05,
            expert: super::ExpertKind::Truth,
        }
    }
}

impl DaggerConfig {
    /// β of round `i`.
    pub fn beta(&self, i: usize) -> f64 {
        (self.beta0 * self.beta_decay.powi(i as i32)).max(self.beta_min)
    }

    /// The learning rate of round `i`: `lr`, halved every `lr_half_life` rounds after
    /// `lr_decay_from`, never below `lr_min` (nor above `lr`).
    pub fn lr_at(&self, i: usize) -> f64 {
        if self.lr_half_life == 0 || i <= self.lr_decay_from {
            return self.lr;
        }
        let halvings = (i - self.lr_decay_from) as f64 / self.lr_half_life as f64;
        (self.lr * 0.5f64.powf(halvings)).max(self.lr_min.min(self.lr))
    }
}

/// Which stage a run trains.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Stage {
    #[default]
    Dagger,
    Sac,
}

/// The option-critic stage (orion-reference.md §11.5); defaults are the reference's.
#[derive(Clone, Debug, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SacConfig {
    pub episodes: usize,
    pub episodes_per_round: usize,
    pub replay_size: usize,
    pub min_replay: usize,
    pub batch: usize,
    pub updates_per_episode: usize,
    pub lr: f64,
    pub alpha_lr: f64,
    pub log_alpha_init: f64,
    pub gamma: f64,
    pub entropy_scale: f64,
    pub policy_clip: f64,
    pub critic_clip: f64,
    pub target_every: usize,
    pub termination_weight: f64,
    pub critic_warmup: u64,
}

impl Default for SacConfig {
    fn default() -> Self {
        SacConfig {
            episodes: 60_000,
            episodes_per_round: 8,
            replay_size: 10_000,
            min_replay: 5_000,
            batch: 64,
            updates_per_episode: 4,
            lr: 1e-5,
            alpha_lr: 1e-4,
            log_alpha_init: -2.0,
            gamma: 0.99,
            entropy_scale: 0.05,
            policy_clip: 100.0,
            critic_clip: 20_000.0,
            target_every: 128,
            termination_weight: 0.05,
            critic_warmup: 0,
        }
    }
}

impl SacConfig {
    /// The temperature's entropy target: entropy_scale · ln 25.
    pub fn target_entropy(&self) -> f64 {
        self.entropy_scale * (super::SLOTS as f64).ln()
    }

    /// Rounds of the whole run.
    pub fn rounds(&self) -> usize {
        self.episodes.div_ceil(self.episodes_per_round.max(1))
    }

    fn validate(&self, bad: &dyn Fn(&str, String) -> InputResult<()>) -> InputResult<()> {
        if self.episodes > 100_000_000 {
            return bad("sac.episodes", format!("{} is absurd", self.episodes));
        }
        if self.episodes_per_round == 0 || self.episodes_per_round > 10_000 {
            return bad("sac.episodes_per_round", format!("must be 1..=10000, got {}", self.episodes_per_round));
        }
        if self.batch == 0 || self.batch > 4096 {
            return bad("sac.batch", format!("must be 1..=4096, got {}", self.batch));
        }
        // A transition's states take about 0.1 MB (two graphs' features and edges, the critic's
        // ground-truth graph), so the replay is capped where it would need ≈ 10 GB.
        if self.replay_size < self.batch || self.replay_size > crate::limits::MAX_REPLAY {
            return bad(
                "sac.replay_size",
                format!(
                    "must be batch..={} (about 0.1 MB per transition), got {}",
                    crate::limits::MAX_REPLAY,
                    self.replay_size
                ),
            );
        }
        if self.min_replay < self.batch || self.min_replay > self.replay_size {
            return bad("sac.min_replay", format!("must be batch..=replay_size, got {}", self.min_replay));
        }
        if self.updates_per_episode > 10_000 {
            return bad("sac.updates_per_episode", format!("{} is absurd", self.updates_per_episode));
        }
        for (f, v) in [("sac.lr", self.lr), ("sac.alpha_lr", self.alpha_lr)] {
            if !(v.is_finite() && v > 0.0 && v < 1.0) {
                return bad(f, format!("must be in (0, 1), got {v}"));
            }
        }
        if !(self.log_alpha_init.is_finite() && self.log_alpha_init.abs() <= 20.0) {
            return bad("sac.log_alpha_init", format!("must be within [-20, 20], got {}", self.log_alpha_init));
        }
        if !(self.gamma.is_finite() && (0.0..1.0).contains(&self.gamma)) {
            return bad("sac.gamma", format!("must be within [0, 1), got {}", self.gamma));
        }
        if !(self.entropy_scale.is_finite() && (0.0..=1.0).contains(&self.entropy_scale)) {
            return bad("sac.entropy_scale", format!("must be within [0, 1], got {}", self.entropy_scale));
        }
        for (f, v) in [("sac.policy_clip", self.policy_clip), ("sac.critic_clip", self.critic_clip)] {
            if !(v.is_finite() && v > 0.0) {
                return bad(f, format!("must be a positive number, got {v}"));
            }
        }
        if self.target_every == 0 || self.target_every > 10_000_000 {
            return bad("sac.target_every", format!("must be 1..=10000000, got {}", self.target_every));
        }
        if !(self.termination_weight.is_finite() && self.termination_weight >= 0.0) {
            return bad("sac.termination_weight", format!("must be ≥ 0, got {}", self.termination_weight));
        }
        Ok(())
    }
}

#[derive(Clone, Debug, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct EvalConfig {
    pub every: usize,
    pub agents: usize,
}

impl Default for EvalConfig {
    fn default() -> Self {
        EvalConfig { every: 5, agents: 3 }
    }
}

#[derive(Clone, Debug, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct CheckpointConfig {
    pub every: usize,
}

impl Default for CheckpointConfig {
    fn default() -> Self {
        CheckpointConfig { every: 5 }
    }
}

#[derive(Clone, Debug, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    pub seed: u64,
    pub prior_dir: PathBuf,
    pub truth_dir: PathBuf,
    pub agents: Vec<usize>,
    pub held_out: usize,
    pub max_steps: usize,
    /// Weights a fresh run starts from (a policy safetensors file) instead of a seeded
    /// initialisation; resolved against the config's folder. Not a data field: a resumed run
    /// continues from its checkpoint.
    pub init: Option<PathBuf>,
    /// The stage this run trains (a data field: fixed for a run).
    pub stage: Stage,
    /// Network ablations (a data field).
    pub ablation: crate::planner::Ablation,
    pub dagger: DaggerConfig,
    pub sac: SacConfig,
    pub eval: EvalConfig,
    pub checkpoint: CheckpointConfig,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            seed: 1,
            prior_dir: PathBuf::from("../../../shared/data/orion-maps/maps_priori"),
            truth_dir: PathBuf::from("../../../shared/data/orion-maps/maps_GT"),
            agents: vec![3],
            held_out: 10,
            max_steps: 128,
            init: None,
            stage: Stage::Dagger,
            ablation: Default::default(),
            dagger: DaggerConfig::default(),
            sac: SacConfig::default(),
            eval: EvalConfig::default(),
            checkpoint: CheckpointConfig::default(),
        }
    }
}

impl TrainConfig {
    /// Reads, validates and resolves the paths against the file's folder.
    pub fn load(path: &Path) -> InputResult<TrainConfig> {
        let text = std::fs::read_to_string(path).map_err(|e| InputError::new(path, format!("cannot read: {e}")))?;
        let mut c: TrainConfig = toml::from_str(&text).map_err(|e| {
            let msg = e.message().lines().next().unwrap_or("").to_string();
            InputError::new(path, format!("invalid training config: {}{msg}", locate(&text, e.span())))
        })?;
        let base = path.parent().unwrap_or(Path::new("."));
        for p in [&mut c.prior_dir, &mut c.truth_dir].into_iter().chain(c.init.as_mut()) {
            if p.is_relative() {
                *p = base.join(&*p);
            }
        }
        c.validate(path)?;
        Ok(c)
    }

    pub fn validate(&self, path: &Path) -> InputResult<()> {
        let bad = |field: &str, why: String| Err(InputError::new(path, format!("field `{field}`: {why}")));
        let most = crate::limits::MAX_TRAIN_AGENTS;
        if self.agents.is_empty() || self.agents.iter().any(|&a| a == 0 || a > most) {
            return bad("agents", format!("team sizes must be 1..={most}, got {:?}", self.agents));
        }
        if self.max_steps == 0 || self.max_steps > 10_000 {
            return bad("max_steps", format!("must be 1..=10000, got {}", self.max_steps));
        }
        let d = &self.dagger;
        if d.iterations > 1_000_000 {
            return bad("dagger.iterations", format!("{} is absurd", d.iterations));
        }
        if d.episodes_per_iteration == 0 || d.episodes_per_iteration > 10_000 {
            return bad(
                "dagger.episodes_per_iteration",
                format!("must be 1..=10000, got {}", d.episodes_per_iteration),
            );
        }
        for (f, v) in [("dagger.beta0", d.beta0), ("dagger.beta_decay", d.beta_decay), ("dagger.beta_min", d.beta_min)]
        {
            if !(0.0..=1.0).contains(&v) {
                return bad(f, format!("must be within [0, 1], got {v}"));
            }
        }
        if d.batch == 0 || d.batch > 4096 {
            return bad("dagger.batch", format!("must be 1..=4096, got {}", d.batch));
        }
        if d.dataset_cap < d.batch || d.dataset_cap > 2_000_000 {
            return bad("dagger.dataset_cap", format!("must be batch..=2000000, got {}", d.dataset_cap));
        }
        if d.grad_steps > 100_000 {
            return bad("dagger.grad_steps", format!("{} is absurd", d.grad_steps));
        }
        if !(d.lr.is_finite() && d.lr > 0.0 && d.lr < 1.0) {
            return bad("dagger.lr", format!("must be in (0, 1), got {}", d.lr));
        }
        if !(d.lr_min.is_finite() && d.lr_min > 0.0 && d.lr_min < 1.0) {
            return bad("dagger.lr_min", format!("must be in (0, 1), got {}", d.lr_min));
        }
        if d.lr_half_life > 1_000_000 {
            return bad("dagger.lr_half_life", format!("{} is absurd", d.lr_half_life));
        }
        if !(d.ema.is_finite() && (0.0..1.0).contains(&d.ema)) {
            return bad("dagger.ema", format!("must be within [0, 1), got {}", d.ema));
        }
        if !(d.clip.is_finite() && d.clip > 0.0) {
            return bad("dagger.clip", format!("must be a positive number, got {}", d.clip));
        }
        if !(d.termination_weight.is_finite() && d.termination_weight >= 0.0) {
            return bad("dagger.termination_weight", format!("must be ≥ 0, got {}", d.termination_weight));
        }
        self.sac.validate(&bad)?;
        if let Err(m) = self.ablation.check() {
            return bad("ablation", m);
        }
        if self.eval.agents == 0 || self.eval.agents > 10 {
            return bad("eval.agents", format!("must be 1..=10, got {}", self.eval.agents));
        }
        for (f, p) in [("prior_dir", &self.prior_dir), ("truth_dir", &self.truth_dir)] {
            if !p.is_dir() {
                return bad(f, format!("{} is not a folder", p.display()));
            }
        }
        if let Some(p) = &self.init {
            if !p.is_file() {
                return bad("init", format!("{} is not a file", p.display()));
            }
        }
        Ok(())
    }
}
