//! The DAgger imitation stage: rollouts of the graph-mode episode (the one `eval` runs) with
//! the expert/learner mix, an aggregated dataset, cross-entropy training of the slot pointer
//! and of the termination head, a held-out curve, checkpoints and exact resume.
//!
//! Determinism: every draw comes from a named stream of (seed, round, index); rollouts of a
//! round are independent episodes collected in order, so results do not depend on the thread
//! count. Where a run stops (a budget, a kill) does not change what the rounds compute: a
//! resumed run ends with the same weights as an uninterrupted one (tested).

use std::collections::VecDeque;
use std::fs;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::Context;
use candle_core::{Device, Tensor};
use rand::seq::index::sample as sample_indices;
use rand::RngExt;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::adam::Adam;
use super::config::TrainConfig;
use super::expert::{Expert, ExpertKind, MixPlanner, MixStats};
use super::net::{forward, imitation_loss, Batch, Params, Sample};
use crate::cli::common::episode_seed;
use crate::episode::{EpisodeConfig, EpisodeResult, GraphEpisode};
use crate::error::InputError;
use crate::map::load_orion_pair;
use crate::planner::{AblatedPlanner, GreedyPlanner, OrionPlanner, Planner};
use crate::sensor::stream_rng;

/// Gradient shards per step, computed in parallel and summed in a fixed order.
pub const GRAD_SHARDS: usize = 2;

struct ShardOut {
    grads: candle_core::backprop::GradStore,
    ce: f64,
    bce: f64,
    correct: usize,
}

/// Progress of a run, saved with every checkpoint (`state.json`).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct TrainState {
    /// Rounds completed.
    pub round: usize,
    pub episodes: u64,
    pub grad_steps: u64,
    pub samples_seen: u64,
    /// Wall seconds spent so far over all chunks.
    pub wall_s: f64,
    pub chunks: usize,
}

/// One line of `metrics.jsonl`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Record {
    pub kind: String,
    pub round: usize,
    pub episodes: u64,
    #[serde(flatten)]
    pub values: serde_json::Map<String, serde_json::Value>,
}

/// How long to run in this invocation.
#[derive(Clone, Copy, Debug, Default)]
pub struct Budget {
    /// Stop after this many rounds in this invocation.
    pub rounds: Option<usize>,
    /// Stop after the round during which this many wall seconds passed.
    pub wall_s: Option<f64>,
}

pub struct Trainer {
    pub cfg: TrainConfig,
    pub out: PathBuf,
    pub params: Params,
    pub adam: Adam,
    /// The weight average (`dagger.ema` > 0): the run's policy when present.
    pub ema: Option<Params>,
    pub dataset: VecDeque<Sample>,
    pub state: TrainState,
    train_maps: Vec<(PathBuf, PathBuf)>,
    held_out: Vec<(PathBuf, PathBuf)>,
    threads: usize,
}

fn image_number(p: &Path) -> Option<u64> {
    p.file_stem()?.to_str()?.strip_prefix("img_")?.parse().ok()
}

pub(super) fn training_maps(
    cfg: &TrainConfig,
    cfg_path: &Path,
) -> anyhow::Result<(Vec<(PathBuf, PathBuf)>, Vec<(PathBuf, PathBuf)>)> {
    let mut pairs = crate::cli::common::map_pairs(&cfg.prior_dir, &cfg.truth_dir, None)?;
    pairs.sort_by_key(|(p, _)| image_number(p).unwrap_or(u64::MAX));
    for (p, _) in &pairs {
        let name = p.to_string_lossy();
        if name.contains("_test_") {
            return Err(InputError::new(
                cfg_path,
                format!("field `prior_dir`: {name} is a test map; train on the training pairs only"),
            )
            .into());
        }
    }
    if pairs.len() <= cfg.held_out {
        return Err(InputError::new(
            cfg_path,
            format!("field `held_out`: {} held out of {} map pairs leaves none to train on", cfg.held_out, pairs.len()),
        )
        .into());
    }
    let held = pairs.split_off(pairs.len() - cfg.held_out);
    Ok((pairs, held))
}

/// Files of a run folder.
pub const CHECKPOINT: &str = "checkpoint.safetensors";
pub const POLICY: &str = "policy.safetensors";
pub const DATASET: &str = "dataset.json.zst";
pub const STATE: &str = "state.json";
pub const CONFIG: &str = "config.json";
pub const METRICS: &str = "metrics.jsonl";

pub(super) fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let tmp = path.with_extension("tmp");
    fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    fs::rename(&tmp, path).with_context(|| format!("renaming to {}", path.display()))?;
    Ok(())
}

impl Trainer {
    /// A fresh run writing into `out` (created; refused if it already holds a run).
    pub fn new(cfg: TrainConfig, cfg_path: &Path, out: &Path, threads: usize) -> anyhow::Result<Trainer> {
        if out.join(STATE).exists() {
            return Err(InputError::new(out, "already holds a training run; use --resume to continue it").into());
        }
        fs::create_dir_all(out).map_err(|e| InputError::new(out, format!("cannot create the run folder: {e}")))?;
        let (train_maps, held_out) = training_maps(&cfg, cfg_path)?;
        let params = match &cfg.init {
            Some(w) => Params::from_state_dict(&crate::nn::read_state_dict(w, None)?, w)?,
            None => Params::init(cfg.seed)?,
        };
        if cfg.ablation.without_option {
            params.zero_options()?;
        }
        let adam = Adam::new(cfg.dagger.lr, &params.vars)?;
        let ema = if cfg.dagger.ema > 0.0 { Some(params.deep_copy()?) } else { None };
        fs::write(out.join(CONFIG), serde_json::to_string_pretty(&cfg)?)?;
        fs::write(out.join(METRICS), "")?;
        Ok(Trainer {
            cfg,
            out: out.to_path_buf(),
            params,
            adam,
            ema,
            dataset: VecDeque::new(),
            state: TrainState::default(),
            train_maps,
            held_out,
            threads,
        })
    }

    /// Continues the run in `out`. The data fields (seed, map folders, team sizes, held-out
    /// count, step limit) must equal the run's; the `[dagger]`, `[eval]` and `[checkpoint]`
    /// sections may change (a longer run, a learning-rate decay, a weight average), and a
    /// change is logged to `metrics.jsonl` as a `config` record at the round it takes effect.
    /// With the config unchanged, the resumed run computes exactly what the uninterrupted
    /// one would.
    pub fn resume(cfg: TrainConfig, cfg_path: &Path, out: &Path, threads: usize) -> anyhow::Result<Trainer> {
        let (state, saved): (TrainState, TrainConfig) = open_run(&cfg, cfg_path, out)?;
        let changed = saved.dagger != cfg.dagger || saved.eval != cfg.eval || saved.checkpoint != cfg.checkpoint;
        let (train_maps, held_out) = training_maps(&cfg, cfg_path)?;
        let ck = out.join(CHECKPOINT);
        let (params, adam, ema) = load_checkpoint(&ck, cfg.dagger.lr)?;
        let ema = match (cfg.dagger.ema > 0.0, ema) {
            (true, Some(e)) => Some(e),
            (true, None) => Some(params.deep_copy()?),
            (false, _) => None,
        };
        let dataset = read_dataset(&out.join(DATASET))?;
        // Drop metric lines of rounds after the checkpoint (they will be recomputed).
        truncate_metrics(out, state.round)?;
        fs::write(out.join(CONFIG), serde_json::to_string_pretty(&cfg)?)?;
        let t =
            Trainer { cfg, out: out.to_path_buf(), params, adam, ema, dataset, state, train_maps, held_out, threads };
        if changed {
            t.log(
                "config",
                serde_json::json!({
                    "dagger": t.cfg.dagger, "eval": t.cfg.eval, "checkpoint": t.cfg.checkpoint,
                }),
            )?;
        }
        Ok(t)
    }

    /// The run's policy: the weight average when one is kept, else the trained parameters.
    pub fn policy(&self) -> &Params {
        self.ema.as_ref().unwrap_or(&self.params)
    }

    fn log(&self, kind: &str, values: serde_json::Value) -> anyhow::Result<()> {
        append_record(&self.out, kind, self.state.round, self.state.episodes, values)
    }

    /// Runs rounds until the configured count or the budget; writes a checkpoint at the end.
    pub fn run(&mut self, budget: Budget, bar: &indicatif::ProgressBar) -> anyhow::Result<()> {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(self.threads).build()?;
        let started = Instant::now();
        let wall0 = self.state.wall_s;
        self.state.chunks += 1;
        if self.state.round == 0 && self.cfg.eval.every > 0 {
            let greedy = self.evaluate(&pool, None)?;
            self.log("eval_greedy", summary_json(&greedy))?;
            let e = self.evaluate(&pool, Some(Arc::new(self.policy().inference_net()?)))?;
            self.log("eval", summary_json(&e))?;
        }
        let mut done_here = 0;
        let mut rolling: VecDeque<bool> = VecDeque::new();
        while self.state.round < self.cfg.dagger.iterations {
            if budget.rounds.is_some_and(|r| done_here >= r) {
                break;
            }
            if budget.wall_s.is_some_and(|w| started.elapsed().as_secs_f64() >= w) {
                break;
            }
            let t0 = Instant::now();
            let (results, stats) = self.rollouts(&pool)?;
            let t_roll = t0.elapsed().as_secs_f64();
            for r in &results {
                rolling.push_back(r.success);
                if rolling.len() > 50 {
                    rolling.pop_front();
                }
            }
            let t1 = Instant::now();
            let (ce, bce, acc) = self.train_round(&pool)?;
            let t_train = t1.elapsed().as_secs_f64();
            self.state.round += 1;
            done_here += 1;
            let succ = results.iter().filter(|r| r.success).count() as f64 / results.len().max(1) as f64;
            self.log(
                "round",
                serde_json::json!({
                    "beta": self.cfg.dagger.beta(self.state.round - 1),
                    "loss_ce": ce, "loss_termination": bce, "train_accuracy": acc,
                    "rollout_success": succ,
                    "rollout_agreement": stats.agree as f64 / stats.learner_evaluated.max(1) as f64,
                    "dataset": self.dataset.len(), "decisions": stats.decisions,
                    "rollout_s": t_roll, "train_s": t_train, "lr": self.adam.lr,
                }),
            )?;
            let eps = self.state.episodes as f64 / (wall0 + started.elapsed().as_secs_f64()).max(1e-9);
            let rs = rolling.iter().filter(|&&s| s).count() as f64 / rolling.len().max(1) as f64;
            bar.set_position(self.state.round as u64);
            bar.set_message(format!(
                "{:.2} ep/s · ce {ce:.3} · term {bce:.3} · acc {:.0}% · rolling success {:.0}% · β {:.2}",
                eps,
                acc * 100.0,
                rs * 100.0,
                self.cfg.dagger.beta(self.state.round - 1)
            ));
            let last = self.state.round == self.cfg.dagger.iterations;
            if self.cfg.eval.every > 0 && (self.state.round % self.cfg.eval.every == 0 || last) {
                let e = self.evaluate(&pool, Some(Arc::new(self.policy().inference_net()?)))?;
                self.log("eval", summary_json(&e))?;
            }
            if self.cfg.checkpoint.every > 0 && self.state.round % self.cfg.checkpoint.every == 0 && !last {
                self.state.wall_s = wall0 + started.elapsed().as_secs_f64();
                self.save()?;
            }
        }
        self.state.wall_s = wall0 + started.elapsed().as_secs_f64();
        self.save()
    }

    /// The episodes of the current round, in parallel; their samples join the dataset.
    fn rollouts(&mut self, pool: &rayon::ThreadPool) -> anyhow::Result<(Vec<EpisodeResult>, MixStats)> {
        let round = self.state.round;
        let beta = self.cfg.dagger.beta(round);
        let net = if beta < 1.0 { Some(Arc::new(self.policy().inference_net()?)) } else { None };
        let n = self.cfg.dagger.episodes_per_iteration;
        let cfg = &self.cfg;
        let maps = &self.train_maps;
        let outs: Vec<anyhow::Result<(Vec<Sample>, MixStats, EpisodeResult)>> = pool.install(|| {
            (0..n)
                .into_par_iter()
                .map(|e| {
                    let (mut ep, mut rng) = training_episode(cfg, maps, (round * n + e) as u64, "dagger-episode")?;
                    let expert = match cfg.dagger.expert {
                        ExpertKind::Truth => Expert::truth(ep.privileged_gt(), &ep.belief.targets),
                        ExpertKind::Belief => Expert::belief(&ep.belief.targets),
                    };
                    let mut planner = MixPlanner::new(net.clone(), expert, beta, cfg.dagger.sample, rng.random());
                    planner.ablation = cfg.ablation;
                    let r = ep.run(&mut planner).with_context(|| format!("rollout on {}", ep.name))?;
                    Ok((std::mem::take(&mut planner.samples), planner.stats, r))
                })
                .collect()
        });
        let mut results = Vec::with_capacity(n);
        let mut stats = MixStats::default();
        for o in outs {
            let (samples, s, r) = o?;
            stats.decisions += s.decisions;
            stats.expert_executed += s.expert_executed;
            stats.agree += s.agree;
            stats.learner_evaluated += s.learner_evaluated;
            self.state.samples_seen += samples.len() as u64;
            self.dataset.extend(samples);
            results.push(r);
        }
        while self.dataset.len() > self.cfg.dagger.dataset_cap {
            self.dataset.pop_front();
        }
        self.state.episodes += n as u64;
        Ok((results, stats))
    }

    /// The gradient steps of one round; returns mean (cross-entropy, termination BCE, accuracy).
    fn train_round(&mut self, pool: &rayon::ThreadPool) -> anyhow::Result<(f64, f64, f64)> {
        let d = &self.cfg.dagger;
        let b = d.batch.min(self.dataset.len());
        if b == 0 {
            return Ok((0.0, 0.0, 0.0));
        }
        let (mut ce_sum, mut bce_sum, mut acc_sum) = (0.0, 0.0, 0.0);
        self.adam.lr = d.lr_at(self.state.round);
        for g in 0..d.grad_steps {
            let mut rng = stream_rng(self.cfg.seed, (self.state.round * 100_000 + g) as u64, "dagger-batch");
            let idx = sample_indices(&mut rng, self.dataset.len(), b).into_vec();
            let samples: Vec<&Sample> = idx.iter().map(|&i| &self.dataset[i]).collect();
            // Data parallel over a fixed number of shards (results do not depend on threads):
            // each shard's mean loss is weighted by its share of the batch.
            let shards: Vec<&[&Sample]> = samples.chunks(b.div_ceil(GRAD_SHARDS)).collect();
            let params = &self.params;
            let tw = if self.cfg.ablation.without_option { 0.0 } else { d.termination_weight };
            let parts: Vec<candle_core::Result<ShardOut>> = pool.install(|| {
                shards
                    .par_iter()
                    .map(|sh| {
                        let batch = Batch::from_samples(sh)?;
                        let f = forward(params, &batch)?;
                        let (ce, bce) = imitation_loss(&f, &batch)?;
                        let w = sh.len() as f64 / b as f64;
                        let loss = ((&ce + (&bce * tw)?)? * w)?;
                        let grads = loss.backward()?;
                        let am = f.logp.argmax(1)?.to_vec1::<u32>()?;
                        let correct = am.iter().zip(sh.iter()).filter(|(a, s)| **a as usize == s.action).count();
                        Ok(ShardOut {
                            grads,
                            ce: ce.to_scalar::<f32>()? as f64 * w,
                            bce: bce.to_scalar::<f32>()? as f64 * w,
                            correct,
                        })
                    })
                    .collect()
            });
            let mut parts = parts.into_iter().collect::<candle_core::Result<Vec<_>>>()?;
            let mut grads = parts.remove(0);
            for p in parts {
                for v in self.params.vars.values() {
                    if let Some(g2) = p.grads.get(v.as_tensor()) {
                        let sum = match grads.grads.get(v.as_tensor()) {
                            Some(g1) => (g1.detach() + g2.detach())?,
                            None => g2.detach(),
                        };
                        grads.grads.insert(v.as_tensor(), sum);
                    }
                }
                grads.ce += p.ce;
                grads.bce += p.bce;
                grads.correct += p.correct;
            }
            self.adam.step(&self.params.vars, &grads.grads, Some(d.clip))?;
            if self.cfg.ablation.without_option {
                self.params.zero_options()?;
            }
            if let Some(ema) = &self.ema {
                ema.blend(&self.params, d.ema)?;
            }
            ce_sum += grads.ce;
            bce_sum += grads.bce;
            acc_sum += grads.correct as f64 / b as f64;
            self.state.grad_steps += 1;
        }
        let k = d.grad_steps.max(1) as f64;
        Ok((ce_sum / k, bce_sum / k, acc_sum / k))
    }

    /// Greedy (`net` = None) or the learner on the held-out maps.
    fn evaluate(
        &self,
        pool: &rayon::ThreadPool,
        net: Option<Arc<crate::nn::PolicyNet>>,
    ) -> anyhow::Result<Vec<EpisodeResult>> {
        evaluate_held_out(pool, &self.held_out, &self.cfg, net)
    }

    /// Writes the checkpoint, the bare policy, the dataset and (last, as the commit point)
    /// the run state.
    pub fn save(&self) -> anyhow::Result<()> {
        save_checkpoint(&self.out.join(CHECKPOINT), &self.params, &self.adam, self.ema.as_ref(), &self.state)?;
        let sd = self.policy().state_dict()?;
        let tmp = self.out.join("policy.tmp");
        candle_core::safetensors::save(&sd.tensors, &tmp)?;
        fs::rename(&tmp, self.out.join(POLICY))?;
        write_dataset(&self.out.join(DATASET), &self.dataset)?;
        write_atomic(&self.out.join(STATE), serde_json::to_string_pretty(&self.state)?.as_bytes())
    }
}

/// Rollout `idx` of a run: its stream (named `purpose`) draws the training pair and the team
/// size; the stream is returned for the rollout's further draws.
pub(super) fn training_episode(
    cfg: &TrainConfig,
    maps: &[(PathBuf, PathBuf)],
    idx: u64,
    purpose: &str,
) -> anyhow::Result<(GraphEpisode, rand_chacha::ChaCha8Rng)> {
    let mut rng = stream_rng(cfg.seed, idx, purpose);
    let (prior, truth) = &maps[rng.random_range(0..maps.len())];
    let agents = cfg.agents[rng.random_range(0..cfg.agents.len())];
    let pair = load_orion_pair(prior, truth, agents)?;
    let ecfg = EpisodeConfig {
        max_steps: cfg.max_steps,
        seed: episode_seed(cfg.seed ^ idx, &pair.name()),
        ..Default::default()
    };
    Ok((GraphEpisode::new(&pair, agents, ecfg)?, rng))
}

/// Reads a run folder's state and saved config for a resume and checks `cfg` against the
/// run's: the data fields (seed, map folders, team sizes, held-out count, step limit, stage,
/// ablation) must be equal; `[dagger]`, `[sac]`, `[eval]`, `[checkpoint]` and `init` may
/// differ. Returns the state and the saved config.
pub(super) fn open_run<S: serde::de::DeserializeOwned>(
    cfg: &TrainConfig,
    cfg_path: &Path,
    out: &Path,
) -> anyhow::Result<(S, TrainConfig)> {
    let state_path = out.join(STATE);
    let state: S = serde_json::from_str(
        &fs::read_to_string(&state_path)
            .map_err(|e| InputError::new(&state_path, format!("no training run to resume: {e}")))?,
    )
    .map_err(|e| InputError::new(&state_path, format!("unreadable run state: {e}")))?;
    let saved: TrainConfig = serde_json::from_str(&fs::read_to_string(out.join(CONFIG))?)
        .map_err(|e| InputError::new(out.join(CONFIG), format!("unreadable: {e}")))?;
    let data_fields = |c: &TrainConfig| {
        let mut c = c.clone();
        c.dagger = Default::default();
        c.sac = Default::default();
        c.eval = Default::default();
        c.checkpoint = Default::default();
        c.init = None;
        c
    };
    if data_fields(&saved) != data_fields(cfg) {
        return Err(InputError::new(
            cfg_path,
            format!(
                "differs from the config of the run in {} in a data field (seed, prior_dir, truth_dir, agents, \
                 held_out, max_steps, stage, ablation); only [dagger], [sac], [eval] and [checkpoint] may change",
                out.display()
            ),
        )
        .into());
    }
    Ok((state, saved))
}

/// Greedy (`net` = None) or a policy on the held-out maps (`[eval] agents`, seeded per map).
pub(super) fn evaluate_held_out(
    pool: &rayon::ThreadPool,
    held_out: &[(PathBuf, PathBuf)],
    cfg: &TrainConfig,
    net: Option<Arc<crate::nn::PolicyNet>>,
) -> anyhow::Result<Vec<EpisodeResult>> {
    let agents = cfg.eval.agents;
    let seed = cfg.seed;
    let max_steps = cfg.max_steps;
    pool.install(|| {
        held_out
            .par_iter()
            .map(|(prior, truth)| {
                let pair = load_orion_pair(prior, truth, agents)?;
                let ecfg = EpisodeConfig { max_steps, seed: episode_seed(seed, &pair.name()), ..Default::default() };
                let mut ep = GraphEpisode::new(&pair, agents, ecfg)?;
                let mut planner: Box<dyn Planner> = match &net {
                    Some(n) if cfg.ablation.is_none() => Box::new(OrionPlanner::new(n.clone())),
                    Some(n) => Box::new(AblatedPlanner::new(Box::new(OrionPlanner::new(n.clone())), cfg.ablation)),
                    None => Box::new(GreedyPlanner),
                };
                ep.run(planner.as_mut())
            })
            .collect()
    })
}

/// Appends one record to a run's `metrics.jsonl`.
pub(super) fn append_record(
    out: &Path,
    kind: &str,
    round: usize,
    episodes: u64,
    values: serde_json::Value,
) -> anyhow::Result<()> {
    let values = match values {
        serde_json::Value::Object(m) => m,
        _ => Default::default(),
    };
    let r = Record { kind: kind.into(), round, episodes, values };
    let mut f = fs::OpenOptions::new().append(true).create(true).open(out.join(METRICS))?;
    writeln!(f, "{}", serde_json::to_string(&r)?)?;
    Ok(())
}

/// Keeps only the metric lines of rounds up to `round` (a resumed run recomputes the rest).
pub(super) fn truncate_metrics(out: &Path, round: usize) -> anyhow::Result<()> {
    let mpath = out.join(METRICS);
    let kept: Vec<String> = fs::read_to_string(&mpath)
        .unwrap_or_default()
        .lines()
        .filter(|l| serde_json::from_str::<Record>(l).map(|r| r.round <= round).unwrap_or(false))
        .map(str::to_owned)
        .collect();
    fs::write(&mpath, kept.iter().map(|l| format!("{l}\n")).collect::<String>())?;
    Ok(())
}

pub(super) fn summary_json(eps: &[EpisodeResult]) -> serde_json::Value {
    let ok: Vec<&EpisodeResult> = eps.iter().filter(|e| e.success).collect();
    let mean = |f: &dyn Fn(&EpisodeResult) -> f64| {
        if ok.is_empty() {
            serde_json::Value::Null
        } else {
            serde_json::json!(ok.iter().map(|e| f(e)).sum::<f64>() / ok.len() as f64)
        }
    };
    serde_json::json!({
        "success": ok.len() as f64 / eps.len().max(1) as f64,
        "n": eps.len(),
        "makespan": mean(&|e| e.max_dist),
        "steps": mean(&|e| e.steps as f64),
        "explored": eps.iter().map(|e| e.explored_rate).sum::<f64>() / eps.len().max(1) as f64,
    })
}

/// Checkpoint layout (one safetensors file): `policy_model.<name>`,
/// `policy_optimizer.exp_avg.<name>`, `policy_optimizer.exp_avg_sq.<name>`,
/// `policy_optimizer.step`, `episode` — the reference's checkpoint entries, flattened — plus
/// `policy_ema.<name>` when a weight average is kept.
pub fn save_checkpoint(
    path: &Path,
    p: &Params,
    adam: &Adam,
    ema: Option<&Params>,
    st: &TrainState,
) -> anyhow::Result<()> {
    let mut t = std::collections::HashMap::new();
    if let Some(e) = ema {
        e.export("policy_ema", &mut t)?;
    }
    p.export("policy_model", &mut t)?;
    adam.export("policy_optimizer", &mut t)?;
    t.insert("episode".into(), Tensor::new(&[st.episodes as i64], &Device::Cpu)?);
    let tmp = path.with_extension("tmp");
    candle_core::safetensors::save(&t, &tmp)?;
    fs::rename(&tmp, path)?;
    Ok(())
}

/// The parameters, the optimiser and the weight average (when the checkpoint has one).
pub fn load_checkpoint(path: &Path, lr: f64) -> anyhow::Result<(Params, Adam, Option<Params>)> {
    let sd = crate::nn::read_state_dict(path, Some("policy_model"))?;
    let params = Params::from_state_dict(&sd, path)?;
    let ema = match crate::nn::read_state_dict(path, Some("policy_ema")) {
        Ok(e) if e.entry.as_deref() == Some("policy_ema") => Some(Params::from_state_dict(&e, path)?),
        _ => None,
    };
    let all = candle_core::safetensors::load(path, &Device::Cpu)
        .map_err(|e| InputError::new(path, format!("unreadable checkpoint: {e}")))?;
    let adam = Adam::import(&all, path, "policy_optimizer", &params.vars, lr)?;
    Ok((params, adam, ema))
}

/// A zstd-compressed JSON Lines file written beside its path and renamed into place when
/// finished (datasets and replays).
pub(super) struct LinesWriter {
    enc: zstd::Encoder<'static, std::io::BufWriter<fs::File>>,
    tmp: PathBuf,
    path: PathBuf,
}

impl LinesWriter {
    pub(super) fn create(path: &Path) -> anyhow::Result<LinesWriter> {
        let tmp = path.with_extension("tmp");
        let f = fs::File::create(&tmp).with_context(|| format!("writing {}", tmp.display()))?;
        Ok(LinesWriter { enc: zstd::Encoder::new(std::io::BufWriter::new(f), 3)?, tmp, path: path.to_path_buf() })
    }

    pub(super) fn put<T: Serialize>(&mut self, v: &T) -> anyhow::Result<()> {
        serde_json::to_writer(&mut self.enc, v)?;
        self.enc.write_all(b"\n")?;
        Ok(())
    }

    pub(super) fn finish(self) -> anyhow::Result<()> {
        self.enc.finish()?.flush()?;
        fs::rename(&self.tmp, &self.path).with_context(|| format!("renaming to {}", self.path.display()))?;
        Ok(())
    }
}

/// The lines of a file [`LinesWriter`] wrote, parsed one by one; `what` names the file's kind
/// in errors ("dataset", "replay").
pub(super) fn read_lines<T: serde::de::DeserializeOwned>(
    path: &Path,
    what: &str,
    mut each: impl FnMut(usize, T) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let f = fs::File::open(path).map_err(|e| InputError::new(path, format!("cannot open the {what}: {e}")))?;
    let dec = std::io::BufReader::new(zstd::Decoder::new(f)?);
    for (i, line) in dec.lines().enumerate() {
        let line = line.map_err(|e| InputError::new(path, format!("corrupt {what}: {e}")))?;
        let v = serde_json::from_str(&line).map_err(|e| InputError::new(path, format!("{what} line {i}: {e}")))?;
        each(i, v)?;
    }
    Ok(())
}

fn write_dataset(path: &Path, d: &VecDeque<Sample>) -> anyhow::Result<()> {
    let mut w = LinesWriter::create(path)?;
    for s in d {
        w.put(s)?;
    }
    w.finish()
}

fn read_dataset(path: &Path) -> anyhow::Result<VecDeque<Sample>> {
    let mut out = VecDeque::new();
    read_lines(path, "dataset", |_, s: Sample| {
        out.push_back(s);
        Ok(())
    })?;
    Ok(out)
}
