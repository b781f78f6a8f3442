//! The option-critic stage (orion-reference.md §11): discrete soft actor-critic with two
//! critics and their target copies, the privileged critic state, the reference's rewards,
//! replay, γ, temperature target and clipping.
//!
//! - **Rollouts** are the graph-mode episode `eval` runs, under the reference's dual-stage
//!   rules, with the policy's moves sampled from its distribution and its own option. Every
//!   decision of an agent (scripted ones too, stored with option 0 and the scripted node's
//!   slot) is a transition; an agent's last one ends when it is done (no bootstrap), or at the
//!   step limit (bootstrapped from the state it was left in).
//! - **Losses** (per update, a batch drawn without replacement from the replay):
//!   - critics: y = r + γ(1 − done)·Σₐ π'(a)·(min(Q1ᵗ, Q2ᵗ)(s', a) − α·log π'(a)), the target
//!     critics conditioned on the option held at s'; each critic minimises the squared error
//!     of Q(s, a_taken) with the option held at s;
//!   - policy: Σₐ π(a)·(α·log π(a) − min(Q1, Q2)(s, a)) with the network's own option;
//!   - termination: A = maxₐ Q(s, a, 1 − o) − maxₐ Q(s, a, o), log p = the log-likelihood of
//!     the stored termination, L = −mean(log p · A) **per sample**. The reference multiplies a
//!     [B, 1] by a [B, 1, 1] tensor, which broadcasts to [B, B, 1] and turns the loss into
//!     −mean(log p)·mean(A); here each sample's log-likelihood meets its own advantage (a
//!     test shows the difference);
//!   - temperature: −log α·(Σ π log π + H_target), H_target = 0.05·ln 25.
//! - **Targets** are hard copies of the critics every `target_every` updates.
//!
//! Not carried over: the reference's training-only A* trick (episodes ≥ 3000) and its
//! training finish rule (all agents reached); rollouts use the test rules `eval` uses. The
//! reference's last transition of an agent carries the team's done flag (usually 0); here an
//! agent's own end stops bootstrapping.
//!
//! Determinism as for DAgger: every draw comes from a named stream of (seed, index); the
//! round's episodes join the replay in order; a resumed run ends as an uninterrupted one.

use std::collections::{BTreeMap, HashMap as StdHashMap, VecDeque};
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::Context;
use candle_core::{DType, Device, Tensor, Var, D};
use rand::seq::index::sample as sample_indices;
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::adam::Adam;
use super::config::{Stage, TrainConfig};
use super::critic::{CriticGraph, CriticState};
use super::expert::sample_slot;
use super::net::{forward_own_option, Batch, Params, SLOTS};
use super::qnet::{q_encode, q_head, qnet_init, QBatch};
use super::reward::{RewardTerms, RewardTracker};
use super::trainer::{
    append_record, evaluate_held_out, open_run, read_lines, summary_json, training_episode, training_maps,
    truncate_metrics, write_atomic, Budget, LinesWriter, CONFIG, METRICS, POLICY, STATE,
};
use crate::episode::{EpisodeResult, GraphEpisode};
use crate::error::InputError;
use crate::graph::key_of_coords;
use crate::nn::{PolicyNet, QNet, StateDict};
use crate::observe::Observation;
use crate::planner::{Ablation, Decision, Planner, StageRules, TeamView};
use crate::sensor::stream_rng;

/// Files of a SAC run folder (besides the DAgger ones it shares).
pub const SAC_CHECKPOINT: &str = "sac_checkpoint.safetensors";
pub const REPLAY: &str = "replay.json.zst";

/// What an agent saw at a decision: its observation and its critic state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SacState {
    pub obs: Observation,
    pub critic: CriticState,
}

/// One agent's decision and what followed.
#[derive(Clone, Debug)]
pub struct Transition {
    pub s: Arc<SacState>,
    /// Slot taken (into `s.obs.current_edge`).
    pub action: usize,
    /// Option held after the decision.
    pub option: u8,
    /// The option changed at this decision.
    pub is_term: bool,
    pub reward: f32,
    /// The agent is done after this step (no bootstrap).
    pub done: bool,
    /// The agent's next decision state (None when done).
    pub next: Option<Arc<SacState>>,
}

/// A rollout's transitions and summary.
pub struct RolloutOut {
    pub transitions: Vec<Transition>,
    pub result: EpisodeResult,
    pub terms: RewardTerms,
}

/// Samples the policy's moves; keeps what it chose per agent.
struct SamplingPlanner {
    net: Arc<PolicyNet>,
    without_option: bool,
    obs: Vec<Option<Observation>>,
    chosen: Vec<Option<(usize, u8)>>,
    rng: rand_chacha::ChaCha8Rng,
}

impl Planner for SamplingPlanner {
    fn name(&self) -> &str {
        "sac"
    }
    fn rules(&self) -> StageRules {
        StageRules::ReferenceDualStage
    }
    fn needs_observations(&self) -> bool {
        false
    }
    fn decide(&mut self, _view: &TeamView, agents: &[usize]) -> anyhow::Result<Vec<Decision>> {
        let mut out = Vec::with_capacity(agents.len());
        for &a in agents {
            let obs = self.obs[a].as_ref().ok_or_else(|| anyhow::anyhow!("no observation for agent {a}"))?;
            let o = self.net.try_forward(obs)?;
            let slot = sample_slot(&o.logp, self.rng.random());
            let option = if self.without_option { 0 } else { o.option };
            self.chosen[a] = Some((slot, option));
            let p = obs.nodes[obs.current_edge[slot]];
            let next = key_of_coords(p[0], p[1]).ok_or_else(|| anyhow::anyhow!("slot {slot} is not a lattice node"))?;
            out.push(Decision { next, option, logp: None, termination_logit: None });
        }
        Ok(out)
    }
}

fn add_terms(a: &mut RewardTerms, b: &RewardTerms) {
    a.step += b.step;
    a.progress += b.progress;
    a.exploration += b.exploration;
    a.discovery += b.discovery;
    a.rapid += b.rapid;
    a.return_bonus += b.return_bonus;
    a.team += b.team;
    a.finish += b.finish;
}

/// Runs one episode with `net` sampling the moves and returns its transitions.
pub fn rollout(ep: &mut GraphEpisode, net: Arc<PolicyNet>, seed: u64) -> anyhow::Result<RolloutOut> {
    rollout_ablated(ep, net, seed, Ablation::default())
}

/// [`rollout`] with the network's inputs (and the stored observations) under an ablation.
pub fn rollout_ablated(
    ep: &mut GraphEpisode,
    net: Arc<PolicyNet>,
    seed: u64,
    ablation: Ablation,
) -> anyhow::Result<RolloutOut> {
    let n = ep.n_agents();
    let cg = CriticGraph::new(ep);
    let mut rt = RewardTracker::new(ep);
    let mut planner = SamplingPlanner {
        net,
        without_option: ablation.without_option,
        obs: vec![None; n],
        chosen: vec![None; n],
        rng: rand_chacha::ChaCha8Rng::seed_from_u64(seed),
    };
    let mut out = Vec::new();
    let mut pending: Vec<Option<Transition>> = vec![None; n];
    let mut terms = RewardTerms::default();
    while !ep.is_finished() {
        let acting: Vec<usize> = (0..n).filter(|&a| !ep.done[a]).collect();
        let mut states: Vec<Option<(Observation, CriticState)>> = vec![None; n];
        for &a in &acting {
            let built = ep.observe(a);
            let c = cg.state(ep, a, &built);
            let mut obs = built.obs;
            ablation.apply(&mut obs);
            states[a] = Some((obs, c));
        }
        let tokens_now = cg.tokens(&ep.positions);
        let pre = rt.before(ep);
        let mut critics: Vec<Option<CriticState>> = vec![None; n];
        for a in 0..n {
            if let Some((o, c)) = states[a].take() {
                planner.obs[a] = Some(o);
                critics[a] = Some(c);
            }
        }
        planner.chosen = vec![None; n];
        ep.step(&mut planner)?;
        let tokens_next = cg.tokens(&ep.positions);
        let rewards = rt.after(ep, &pre);
        let requested: Vec<[f64; 2]> = ep.records.last().map(|r| r.requested.clone()).unwrap_or_default();
        for &a in &acting {
            let obs = planner.obs[a].take().expect("observation of an acting agent");
            let mut critic = critics[a].take().expect("critic state of an acting agent");
            critic.agent_indices = tokens_now.clone();
            critic.next_indices = tokens_next.clone();
            let (action, option) = match planner.chosen[a] {
                Some(c) => c,
                None => {
                    let want = requested.get(a).copied().unwrap_or([f64::NAN; 2]);
                    let slot = obs
                        .current_edge
                        .iter()
                        .position(|&j| {
                            let p = obs.nodes[j];
                            (p[0] - want[0]).abs() < 1e-6 && (p[1] - want[1]).abs() < 1e-6
                        })
                        .unwrap_or(0);
                    (slot, 0)
                }
            };
            let is_term = option != obs.prev_option;
            let state = Arc::new(SacState { obs, critic });
            if let Some(mut t) = pending[a].take() {
                t.next = Some(state.clone());
                out.push(t);
            }
            let r = rewards[a].unwrap_or_default();
            add_terms(&mut terms, &r);
            let t = Transition {
                s: state,
                action,
                option,
                is_term,
                reward: r.total() as f32,
                done: ep.done[a],
                next: None,
            };
            if ep.done[a] {
                out.push(t);
            } else {
                pending[a] = Some(t);
            }
        }
    }
    // Agents left at the step limit: bootstrap from where they stand.
    let tokens = cg.tokens(&ep.positions);
    for a in 0..n {
        if let Some(mut t) = pending[a].take() {
            let built = ep.observe(a);
            let mut c = cg.state(ep, a, &built);
            c.agent_indices = tokens.clone();
            c.next_indices = tokens.clone();
            let mut obs = built.obs;
            ablation.apply(&mut obs);
            t.next = Some(Arc::new(SacState { obs, critic: c }));
            out.push(t);
        }
    }
    Ok(RolloutOut { transitions: out, result: ep.result("sac"), terms })
}

/// The learner: policy, two critics, their targets, the temperature and their optimisers.
pub struct Learner {
    pub policy: Params,
    pub q1: Params,
    pub q2: Params,
    pub t1: Params,
    pub t2: Params,
    pub log_alpha: Params,
    pub opt_policy: Adam,
    pub opt_q1: Adam,
    pub opt_q2: Adam,
    pub opt_alpha: Adam,
    pub updates: u64,
    /// The w/o-option ablation: option embeddings held at 0, no termination loss.
    pub without_option: bool,
}

/// Losses and statistics of one update.
#[derive(Clone, Copy, Debug, Default)]
pub struct UpdateStats {
    pub q1: f64,
    pub q2: f64,
    pub policy: f64,
    pub termination: f64,
    pub alpha: f64,
    pub entropy: f64,
    pub target: f64,
}

fn scalar(t: &Tensor) -> candle_core::Result<f64> {
    Ok(t.to_dtype(DType::F32)?.flatten_all()?.to_vec1::<f32>()?[0] as f64)
}

fn qnet_of(p: &Params) -> anyhow::Result<QNet> {
    let sd = p.state_dict()?;
    Ok(QNet::from_state_dict(&sd, Path::new("<training critic>"))?)
}

/// Termination loss: −mean_b(log p_b · A_b), log p_b the log-likelihood of sample b's stored
/// termination under logit ℓ_b (the per-sample form; see the module docs).
pub fn termination_loss(logit: &Tensor, is_term: &Tensor, advantage: &Tensor) -> candle_core::Result<Tensor> {
    // log σ(ℓ) = −softplus(−ℓ), softplus(x) = relu(x) + ln(1 + e^(−|x|)).
    let softplus = |x: &Tensor| -> candle_core::Result<Tensor> { x.relu()? + (x.abs()?.neg()?.exp()? + 1.0)?.log()? };
    let log_sig = softplus(&logit.neg()?)?.neg()?;
    let log_sig_neg = softplus(logit)?.neg()?;
    let one_minus = (is_term.neg()? + 1.0)?;
    let lp = ((is_term * &log_sig)? + (one_minus * &log_sig_neg)?)?;
    (lp * advantage)?.mean_all()?.neg()
}

impl Learner {
    pub fn new(policy: Params, seed: u64, cfg: &super::config::SacConfig) -> anyhow::Result<Learner> {
        let q1 = qnet_init(seed ^ 0x51)?;
        let q2 = qnet_init(seed ^ 0x52)?;
        let t1 = q1.deep_copy()?;
        let t2 = q2.deep_copy()?;
        let la = Var::from_tensor(&Tensor::new(&[cfg.log_alpha_init as f32], &Device::Cpu)?)?;
        let log_alpha = Params { vars: BTreeMap::from([("log_alpha".to_string(), la)]) };
        Ok(Learner {
            opt_policy: Adam::new(cfg.lr, &policy.vars)?,
            opt_q1: Adam::new(cfg.lr, &q1.vars)?,
            opt_q2: Adam::new(cfg.lr, &q2.vars)?,
            opt_alpha: Adam::new(cfg.alpha_lr, &log_alpha.vars)?,
            policy,
            q1,
            q2,
            t1,
            t2,
            log_alpha,
            updates: 0,
            without_option: false,
        })
    }

    pub fn alpha(&self) -> anyhow::Result<f64> {
        Ok(scalar(self.log_alpha.get("log_alpha")?)?.exp())
    }

    /// One update on `batch`.
    pub fn update(
        &mut self,
        batch: &[&Transition],
        cfg: &super::config::SacConfig,
        pool: &rayon::ThreadPool,
    ) -> anyhow::Result<UpdateStats> {
        let alpha = self.alpha()?;
        let pol = self.policy.inference_net()?;
        let (q1, q2, t1, t2) = (qnet_of(&self.q1)?, qnet_of(&self.q2)?, qnet_of(&self.t1)?, qnet_of(&self.t2)?);
        let gamma = cfg.gamma;
        // Per sample, without gradients: the critic target, and min(Q1, Q2) at s for the held
        // option and the other one.
        type Pre = (f32, Vec<f32>, Vec<f32>);
        let pre: Vec<anyhow::Result<Pre>> = pool.install(|| {
            batch
                .par_iter()
                .map(|t| {
                    let y = match (&t.next, t.done) {
                        (Some(nx), false) => {
                            let o = pol.try_forward(&nx.obs)?;
                            let opt = nx.obs.prev_option;
                            let a = t1.forward(&nx.critic.qnet_input(opt))?;
                            let b = t2.forward(&nx.critic.qnet_input(opt))?;
                            let mut v = 0f64;
                            for (k, &lp) in o.logp.iter().enumerate() {
                                if lp > -1e7 {
                                    let q = a[k].min(b[k]) as f64;
                                    v += (lp as f64).exp() * (q - alpha * lp as f64);
                                }
                            }
                            t.reward as f64 + gamma * v
                        }
                        _ => t.reward as f64,
                    };
                    let o = t.s.obs.prev_option;
                    let qmin = |opt: u8| -> anyhow::Result<Vec<f32>> {
                        let a = q1.forward(&t.s.critic.qnet_input(opt))?;
                        let b = q2.forward(&t.s.critic.qnet_input(opt))?;
                        Ok(a.iter().zip(&b).map(|(x, y)| x.min(*y)).collect())
                    };
                    Ok((y as f32, qmin(o)?, qmin(1 - o)?))
                })
                .collect()
        });
        let pre = pre.into_iter().collect::<anyhow::Result<Vec<_>>>()?;
        let b = batch.len();
        let dev = Device::Cpu;
        let y = Tensor::from_vec(pre.iter().map(|p| p.0).collect::<Vec<_>>(), b, &dev)?;
        let prev: Vec<u8> = batch.iter().map(|t| t.s.obs.prev_option).collect();
        let mut onehot = vec![0f32; b * SLOTS];
        for (i, t) in batch.iter().enumerate() {
            onehot[i * SLOTS + t.action.min(SLOTS - 1)] = 1.0;
        }
        let onehot = Tensor::from_vec(onehot, (b, SLOTS), &dev)?;
        // Valid slots of each sample (listed and not masked) and the advantage.
        let mut qmin = vec![0f32; b * SLOTS];
        let mut adv = Vec::with_capacity(b);
        for (i, (t, p)) in batch.iter().zip(&pre).enumerate() {
            let obs = &t.s.obs;
            let valid: Vec<usize> =
                (0..obs.current_edge.len().min(SLOTS)).filter(|&k| obs.edge_padding_mask[k] == 0).collect();
            let best = |q: &[f32]| valid.iter().map(|&k| q[k]).fold(f32::NEG_INFINITY, f32::max);
            let a = if valid.is_empty() { 0.0 } else { best(&p.2) - best(&p.1) };
            adv.push(a);
            for &k in &valid {
                qmin[i * SLOTS + k] = p.1[k];
            }
        }
        let qmin = Tensor::from_vec(qmin, (b, SLOTS), &dev)?;
        let adv = Tensor::from_vec(adv, (b, 1), &dev)?;
        let is_term =
            Tensor::from_vec(batch.iter().map(|t| f32::from(u8::from(t.is_term))).collect::<Vec<_>>(), (b, 1), &dev)?;
        let states: Vec<&CriticState> = batch.iter().map(|t| &t.s.critic).collect();
        let obs: Vec<&Observation> = batch.iter().map(|t| &t.s.obs).collect();

        let (q_params, policy) = (&[&self.q1, &self.q2], &self.policy);
        let tw = if self.without_option { 0.0 } else { cfg.termination_weight };
        let train_policy = self.updates >= cfg.critic_warmup;
        type CriticOut = (Vec<candle_core::backprop::GradStore>, Vec<f64>);
        type PolicyOut = Option<(candle_core::backprop::GradStore, f64, f64, f64, Tensor)>;
        let (crit, pol_out): (anyhow::Result<CriticOut>, anyhow::Result<PolicyOut>) = pool.install(|| {
            rayon::join(
                || {
                    let qb = QBatch::new(&states)?;
                    let mut grads = Vec::new();
                    let mut losses = Vec::new();
                    for p in q_params {
                        let h = q_encode(p, &qb)?;
                        let q = q_head(p, &qb, &h, &prev)?;
                        let qa = (q * &onehot)?.sum(D::Minus1)?;
                        let loss = (qa - &y)?.sqr()?.mean_all()?;
                        losses.push(scalar(&loss)?);
                        grads.push(loss.backward()?);
                    }
                    Ok((grads, losses))
                },
                || {
                    if !train_policy {
                        return Ok(None);
                    }
                    let pb = Batch::new(&obs, &prev, None)?;
                    let (f, _) = forward_own_option(policy, &pb)?;
                    let pi = f.logp.exp()?;
                    let inner = ((&f.logp * alpha)? - &qmin)?;
                    let lp = (&pi * inner)?.sum(D::Minus1)?.mean_all()?;
                    let lt = termination_loss(&f.term_logit, &is_term, &adv)?;
                    let loss = (&lp + (&lt * tw)?)?;
                    let g = loss.backward()?;
                    // Σ π log π per sample (masked slots contribute exactly 0).
                    let plogp = (pi * f.logp.maximum(-1e30f64)?)?.sum(D::Minus1)?.detach();
                    let ent = -scalar(&plogp.mean_all()?)?;
                    Ok(Some((g, scalar(&lp)?, scalar(&lt)?, ent, plogp)))
                },
            )
        });
        let (qgrads, qlosses) = crit?;
        let mut qg = qgrads.into_iter();
        if let Some(g) = qg.next() {
            self.opt_q1.step(&self.q1.vars, &g, Some(cfg.critic_clip))?;
        }
        if let Some(g) = qg.next() {
            self.opt_q2.step(&self.q2.vars, &g, Some(cfg.critic_clip))?;
        }
        let (mut lpi, mut lterm, mut entropy) = (f64::NAN, f64::NAN, f64::NAN);
        if let Some((pgrads, a, b, c, plogp)) = pol_out? {
            (lpi, lterm, entropy) = (a, b, c);
            self.opt_policy.step(&self.policy.vars, &pgrads, Some(cfg.policy_clip))?;
            if self.without_option {
                self.policy.zero_options()?;
            }
            // Temperature.
            let la = self.log_alpha.get("log_alpha")?;
            let drive = (plogp + cfg.target_entropy())?.mean_all()?.detach();
            let la_loss = (la.sum_all()? * drive)?.neg()?;
            let ga = la_loss.backward()?;
            self.opt_alpha.step(&self.log_alpha.vars, &ga, None)?;
        }
        self.updates += 1;
        if self.updates % cfg.target_every as u64 == 0 {
            self.t1 = self.q1.deep_copy()?;
            self.t2 = self.q2.deep_copy()?;
        }
        Ok(UpdateStats {
            q1: qlosses.first().copied().unwrap_or(0.0),
            q2: qlosses.get(1).copied().unwrap_or(0.0),
            policy: lpi,
            termination: lterm,
            alpha,
            entropy,
            target: pre.iter().map(|p| p.0 as f64).sum::<f64>() / b.max(1) as f64,
        })
    }
}

/// Progress of a SAC run (`state.json`).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct SacRunState {
    pub round: usize,
    pub episodes: u64,
    pub updates: u64,
    pub transitions_seen: u64,
    pub wall_s: f64,
    pub chunks: usize,
}

/// A SAC run: the learner, the replay and the run folder.
pub struct SacTrainer {
    pub cfg: TrainConfig,
    pub out: PathBuf,
    pub learner: Learner,
    pub replay: VecDeque<Transition>,
    pub state: SacRunState,
    train_maps: Vec<(PathBuf, PathBuf)>,
    held_out: Vec<(PathBuf, PathBuf)>,
    threads: usize,
}

impl SacTrainer {
    pub fn new(cfg: TrainConfig, cfg_path: &Path, out: &Path, threads: usize) -> anyhow::Result<SacTrainer> {
        if cfg.stage != Stage::Sac {
            return Err(InputError::new(cfg_path, "field `stage`: this run is not an option-critic (sac) run").into());
        }
        if out.join(STATE).exists() {
            return Err(InputError::new(out, "already holds a training run; use --resume to continue it").into());
        }
        fs::create_dir_all(out).map_err(|e| InputError::new(out, format!("cannot create the run folder: {e}")))?;
        let (train_maps, held_out) = training_maps(&cfg, cfg_path)?;
        let policy = match &cfg.init {
            Some(w) => Params::from_state_dict(&crate::nn::read_state_dict(w, None)?, w)?,
            None => Params::init(cfg.seed)?,
        };
        let mut learner = Learner::new(policy, cfg.seed, &cfg.sac)?;
        learner.without_option = cfg.ablation.without_option;
        if learner.without_option {
            learner.policy.zero_options()?;
        }
        fs::write(out.join(CONFIG), serde_json::to_string_pretty(&cfg)?)?;
        fs::write(out.join(METRICS), "")?;
        Ok(SacTrainer {
            cfg,
            out: out.to_path_buf(),
            learner,
            replay: VecDeque::new(),
            state: SacRunState::default(),
            train_maps,
            held_out,
            threads,
        })
    }

    pub fn resume(cfg: TrainConfig, cfg_path: &Path, out: &Path, threads: usize) -> anyhow::Result<SacTrainer> {
        let (state, saved): (SacRunState, TrainConfig) = open_run(&cfg, cfg_path, out)?;
        let changed = saved.sac != cfg.sac || saved.eval != cfg.eval || saved.checkpoint != cfg.checkpoint;
        let (train_maps, held_out) = training_maps(&cfg, cfg_path)?;
        let mut learner = load_learner(&out.join(SAC_CHECKPOINT), &cfg.sac)?;
        learner.without_option = cfg.ablation.without_option;
        let replay = read_replay(&out.join(REPLAY))?;
        truncate_metrics(out, state.round)?;
        fs::write(out.join(CONFIG), serde_json::to_string_pretty(&cfg)?)?;
        let t = SacTrainer { cfg, out: out.to_path_buf(), learner, replay, state, train_maps, held_out, threads };
        if changed {
            t.log("config", serde_json::json!({"sac": t.cfg.sac, "eval": t.cfg.eval, "checkpoint": t.cfg.checkpoint}))?;
        }
        Ok(t)
    }

    fn log(&self, kind: &str, v: serde_json::Value) -> anyhow::Result<()> {
        append_record(&self.out, kind, self.state.round, self.state.episodes, v)
    }

    pub fn total_rounds(&self) -> usize {
        self.cfg.sac.rounds()
    }

    pub fn run(&mut self, budget: Budget, bar: &indicatif::ProgressBar) -> anyhow::Result<()> {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(self.threads).build()?;
        let started = Instant::now();
        let wall0 = self.state.wall_s;
        self.state.chunks += 1;
        if self.state.round == 0 && self.cfg.eval.every > 0 {
            self.evaluate(&pool)?;
        }
        let rounds = self.total_rounds();
        let mut done_here = 0;
        while self.state.round < rounds {
            if budget.rounds.is_some_and(|r| done_here >= r)
                || budget.wall_s.is_some_and(|w| started.elapsed().as_secs_f64() >= w)
            {
                break;
            }
            let t0 = Instant::now();
            let outs = self.rollouts(&pool)?;
            let t_roll = t0.elapsed().as_secs_f64();
            let t1 = Instant::now();
            let (mut stats, mut k, mut kp) = (UpdateStats::default(), 0usize, 0usize);
            let mut terms = RewardTerms::default();
            let (mut succ, mut ret) = (0usize, 0f64);
            let n_eps = outs.len();
            for o in outs {
                succ += usize::from(o.result.success);
                ret += o.transitions.iter().map(|t| t.reward as f64).sum::<f64>();
                add_terms(&mut terms, &o.terms);
                self.state.transitions_seen += o.transitions.len() as u64;
                self.replay.extend(o.transitions);
                while self.replay.len() > self.cfg.sac.replay_size {
                    self.replay.pop_front();
                }
                self.state.episodes += 1;
                if self.replay.len() >= self.cfg.sac.min_replay {
                    for _ in 0..self.cfg.sac.updates_per_episode {
                        let s = self.update_once(&pool)?;
                        stats.q1 += s.q1;
                        stats.q2 += s.q2;
                        if s.policy.is_finite() {
                            stats.policy += s.policy;
                            stats.termination += s.termination;
                            stats.entropy += s.entropy;
                            kp += 1;
                        }
                        stats.alpha = s.alpha;
                        stats.target += s.target;
                        k += 1;
                    }
                }
            }
            let t_train = t1.elapsed().as_secs_f64();
            self.state.round += 1;
            done_here += 1;
            let kf = k.max(1) as f64;
            let kpf = kp.max(1) as f64;
            let ne = n_eps.max(1) as f64;
            let alpha = self.learner.alpha()?;
            self.log(
                "sac_round",
                serde_json::json!({
                    "rollout_success": succ as f64 / ne, "return_per_episode": ret / ne,
                    "reward_terms_per_episode": {
                        "step": terms.step / ne, "progress": terms.progress / ne, "exploration": terms.exploration / ne,
                        "discovery": terms.discovery / ne, "rapid": terms.rapid / ne, "return": terms.return_bonus / ne,
                        "team": terms.team / ne, "finish": terms.finish / ne,
                    },
                    "updates": k, "policy_updates": kp, "loss_q1": stats.q1 / kf, "loss_q2": stats.q2 / kf,
                    "loss_policy": stats.policy / kpf, "loss_termination": stats.termination / kpf,
                    "entropy": stats.entropy / kpf, "target_mean": stats.target / kf, "alpha": alpha,
                    "replay": self.replay.len(), "rollout_s": t_roll, "train_s": t_train,
                }),
            )?;
            bar.set_position(self.state.round as u64);
            bar.set_message(format!(
                "{:.2} ep/s · return {:.1} · success {:.0}% · Q {:.3} · π {:.3} · α {:.3} · replay {}",
                self.state.episodes as f64 / (wall0 + started.elapsed().as_secs_f64()).max(1e-9),
                ret / ne,
                100.0 * succ as f64 / ne,
                (stats.q1 + stats.q2) / (2.0 * kf),
                stats.policy / kpf,
                alpha,
                self.replay.len()
            ));
            let last = self.state.round == rounds;
            if self.cfg.eval.every > 0 && (self.state.round % self.cfg.eval.every == 0 || last) {
                self.evaluate(&pool)?;
            }
            if self.cfg.checkpoint.every > 0 && self.state.round % self.cfg.checkpoint.every == 0 && !last {
                self.state.wall_s = wall0 + started.elapsed().as_secs_f64();
                self.save()?;
            }
        }
        self.state.wall_s = wall0 + started.elapsed().as_secs_f64();
        self.save()
    }

    /// The policy on the held-out maps, logged as an `eval` record.
    fn evaluate(&self, pool: &rayon::ThreadPool) -> anyhow::Result<()> {
        let net = Arc::new(self.learner.policy.inference_net()?);
        let e = evaluate_held_out(pool, &self.held_out, &self.cfg, Some(net))?;
        self.log("eval", summary_json(&e))
    }

    fn update_once(&mut self, pool: &rayon::ThreadPool) -> anyhow::Result<UpdateStats> {
        let mut rng = stream_rng(self.cfg.seed, self.learner.updates, "sac-batch");
        let b = self.cfg.sac.batch.min(self.replay.len());
        let idx = sample_indices(&mut rng, self.replay.len(), b).into_vec();
        let batch: Vec<&Transition> = idx.iter().map(|&i| &self.replay[i]).collect();
        let s = self.learner.update(&batch, &self.cfg.sac, pool)?;
        self.state.updates = self.learner.updates;
        Ok(s)
    }

    fn rollouts(&self, pool: &rayon::ThreadPool) -> anyhow::Result<Vec<RolloutOut>> {
        let round = self.state.round;
        let n = self.cfg.sac.episodes_per_round;
        let net = Arc::new(self.learner.policy.inference_net()?);
        let cfg = &self.cfg;
        let maps = &self.train_maps;
        let outs: Vec<anyhow::Result<RolloutOut>> = pool.install(|| {
            (0..n)
                .into_par_iter()
                .map(|e| {
                    let (mut ep, mut rng) = training_episode(cfg, maps, (round * n + e) as u64, "sac-episode")?;
                    let name = ep.name.clone();
                    rollout_ablated(&mut ep, net.clone(), rng.random(), cfg.ablation)
                        .with_context(|| format!("rollout on {name}"))
                })
                .collect()
        });
        outs.into_iter().collect()
    }

    /// Writes the checkpoint, the bare policy, the replay and (last) the run state.
    pub fn save(&self) -> anyhow::Result<()> {
        save_learner(&self.out.join(SAC_CHECKPOINT), &self.learner, self.state.episodes)?;
        let sd = self.learner.policy.state_dict()?;
        let tmp = self.out.join("policy.tmp");
        candle_core::safetensors::save(&sd.tensors, &tmp)?;
        fs::rename(&tmp, self.out.join(POLICY))?;
        write_replay(&self.out.join(REPLAY), &self.replay)?;
        write_atomic(&self.out.join(STATE), serde_json::to_string_pretty(&self.state)?.as_bytes())
    }
}

/// Checkpoint layout (one safetensors file), the reference's entries flattened:
/// `policy_model.*`, `q_net1_model.*`, `q_net2_model.*`, `log_alpha`, the four optimisers'
/// `exp_avg.*`/`exp_avg_sq.*`/`step`, `episode`; plus `target_q_net1_model.*` and
/// `target_q_net2_model.*` (the reference rebuilds its targets on load; exact resume needs them).
pub fn save_learner(path: &Path, l: &Learner, episodes: u64) -> anyhow::Result<()> {
    let mut t = StdHashMap::new();
    l.policy.export("policy_model", &mut t)?;
    l.q1.export("q_net1_model", &mut t)?;
    l.q2.export("q_net2_model", &mut t)?;
    l.t1.export("target_q_net1_model", &mut t)?;
    l.t2.export("target_q_net2_model", &mut t)?;
    t.insert("log_alpha".into(), l.log_alpha.get("log_alpha")?.copy()?);
    l.opt_policy.export("policy_optimizer", &mut t)?;
    l.opt_q1.export("q_net1_optimizer", &mut t)?;
    l.opt_q2.export("q_net2_optimizer", &mut t)?;
    l.opt_alpha.export("log_alpha_optimizer", &mut t)?;
    t.insert("episode".into(), Tensor::new(&[episodes as i64], &Device::Cpu)?);
    let tmp = path.with_extension("tmp");
    candle_core::safetensors::save(&t, &tmp)?;
    fs::rename(&tmp, path)?;
    Ok(())
}

fn take_params(all: &StdHashMap<String, Tensor>, path: &Path, prefix: &str, policy: bool) -> anyhow::Result<Params> {
    let pre = format!("{prefix}.");
    let tensors: std::collections::HashMap<String, Tensor> =
        all.iter().filter_map(|(k, v)| k.strip_prefix(&pre).map(|n| (n.to_string(), v.clone()))).collect();
    let sd = StateDict { tensors, entry: Some(prefix.to_string()), format: crate::nn::CheckpointFormat::Safetensors };
    Ok(if policy {
        Params::from_state_dict(&sd, path)?
    } else {
        Params::from_state_dict_specs(&sd, path, &QNet::specs(), &format!("QNet(9,128) state_dict (`{prefix}`)"))?
    })
}

/// Reads a SAC checkpoint back (the learning rates come from the config).
pub fn load_learner(path: &Path, cfg: &super::config::SacConfig) -> anyhow::Result<Learner> {
    let all = candle_core::safetensors::load(path, &Device::Cpu)
        .map_err(|e| InputError::new(path, format!("unreadable SAC checkpoint: {e}")))?;
    let policy = take_params(&all, path, "policy_model", true)?;
    let q1 = take_params(&all, path, "q_net1_model", false)?;
    let q2 = take_params(&all, path, "q_net2_model", false)?;
    let t1 = take_params(&all, path, "target_q_net1_model", false)?;
    let t2 = take_params(&all, path, "target_q_net2_model", false)?;
    let la = all.get("log_alpha").ok_or_else(|| InputError::new(path, "checkpoint lacks `log_alpha`"))?;
    let log_alpha =
        Params { vars: BTreeMap::from([("log_alpha".to_string(), Var::from_tensor(&la.to_dtype(DType::F32)?)?)]) };
    let opt_policy = Adam::import(&all, path, "policy_optimizer", &policy.vars, cfg.lr)?;
    let opt_q1 = Adam::import(&all, path, "q_net1_optimizer", &q1.vars, cfg.lr)?;
    let opt_q2 = Adam::import(&all, path, "q_net2_optimizer", &q2.vars, cfg.lr)?;
    let opt_alpha = Adam::import(&all, path, "log_alpha_optimizer", &log_alpha.vars, cfg.alpha_lr)?;
    let updates = opt_q1.step;
    Ok(Learner {
        policy,
        q1,
        q2,
        t1,
        t2,
        log_alpha,
        opt_policy,
        opt_q1,
        opt_q2,
        opt_alpha,
        updates,
        without_option: false,
    })
}

/// One line of the replay file: a state (written once however many transitions share it) or
/// a transition naming its states by number. `S` is `&SacState` when writing, `SacState` when
/// reading.
#[derive(Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
enum ReplayLine<S> {
    State { id: usize, state: S },
    Transition { s: usize, action: usize, option: u8, is_term: bool, reward: f32, done: bool, next: Option<usize> },
}

fn write_replay(path: &Path, replay: &VecDeque<Transition>) -> anyhow::Result<()> {
    let mut w = LinesWriter::create(path)?;
    let mut ids: StdHashMap<*const SacState, usize> = StdHashMap::new();
    let mut id_of = |st: &Arc<SacState>, w: &mut LinesWriter| -> anyhow::Result<usize> {
        let key = Arc::as_ptr(st);
        if let Some(&i) = ids.get(&key) {
            return Ok(i);
        }
        let i = ids.len();
        ids.insert(key, i);
        w.put(&ReplayLine::State { id: i, state: &**st })?;
        Ok(i)
    };
    for t in replay {
        let s = id_of(&t.s, &mut w)?;
        let next = match &t.next {
            Some(n) => Some(id_of(n, &mut w)?),
            None => None,
        };
        let line: ReplayLine<&SacState> = ReplayLine::Transition {
            s,
            action: t.action,
            option: t.option,
            is_term: t.is_term,
            reward: t.reward,
            done: t.done,
            next,
        };
        w.put(&line)?;
    }
    w.finish()
}

fn read_replay(path: &Path) -> anyhow::Result<VecDeque<Transition>> {
    let mut states: StdHashMap<usize, Arc<SacState>> = StdHashMap::new();
    let mut out = VecDeque::new();
    read_lines(path, "replay", |i, l: ReplayLine<SacState>| {
        match l {
            ReplayLine::State { id, state } => {
                states.insert(id, Arc::new(state));
            }
            ReplayLine::Transition { s, action, option, is_term, reward, done, next } => {
                let get = |id: usize| {
                    states
                        .get(&id)
                        .cloned()
                        .ok_or_else(|| InputError::new(path, format!("replay line {i}: unknown state {id}")))
                };
                let next = match next {
                    Some(n) => Some(get(n)?),
                    None => None,
                };
                out.push_back(Transition { s: get(s)?, action, option, is_term, reward, done, next });
            }
        }
        Ok(())
    })?;
    Ok(out)
}
