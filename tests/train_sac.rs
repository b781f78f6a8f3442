//! The option-critic stage: reward terms on hand-built cases, the trainable critic against the
//! inference critic, the per-sample termination loss, learning and exact resume.

mod nn_common;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use orion_sim::episode::{EpisodeConfig, GraphEpisode};
use orion_sim::graph::NodeKey;
use orion_sim::map::{codes, load_orion_pair, Grid, OrionPair};
use orion_sim::nn::{read_state_dict, PolicyNet, QNet};
use orion_sim::planner::{Decision, Planner, StageRules, TeamView};
use orion_sim::train::{
    q_encode, q_head, qnet_init, reward, rollout, termination_loss, Budget, Learner, Params, QBatch, RewardTracker,
    SacConfig, SacTrainer, StepFacts, TrainConfig, POLICY, SAC_CHECKPOINT,
};

/// §11.2's numbers on two hand-made steps.
#[test]
fn reward_terms_follow_the_spec_numbers() {
    // Pre-arrival: 4 m closer, 3 new path nodes in sight, one teammate target found under the
    // bonus's condition, rapid convergence begins, 4 team nodes observed.
    let pre = StepFacts {
        pre_arrival: true,
        dist_before: 40.0,
        dist_after: 36.0,
        new_path_nodes: 3,
        discoveries: 1,
        rapid_started: true,
        team_nodes: 4,
        ..Default::default()
    };
    let r = reward(&pre);
    assert_eq!(r.step, -0.4);
    assert!((r.progress - 0.125).abs() < 1e-12);
    assert!((r.exploration - 0.15).abs() < 1e-12);
    assert_eq!(r.discovery, 10.0);
    assert_eq!(r.rapid, 20.0);
    assert!((r.team - 0.2).abs() < 1e-12);
    assert!((r.total() - 30.075).abs() < 1e-9, "{}", r.total());
    // Post-arrival: progress, path nodes and rapid convergence do not apply; the return after
    // useful exploration and the finish bonus do.
    let post = StepFacts { pre_arrival: false, returned_useful: true, all_done: true, ..pre };
    let r = reward(&post);
    assert_eq!((r.progress, r.exploration, r.rapid), (0.0, 0.0, 0.0));
    assert!((r.total() - (-0.4 + 10.0 + 20.0 + 0.2 + 25.0)).abs() < 1e-9, "{}", r.total());
    // Without useful exploration, no return bonus.
    let r = reward(&StepFacts { returned_useful: false, ..post });
    assert_eq!(r.return_bonus, 0.0);
}

/// An open 40 m × 24 m room with one agent at world (0, 0) and its target at node (4, 2).
fn open_room() -> OrionPair {
    let (w, h) = (100usize, 60usize);
    let mut g = Grid::filled(w, h, codes::FREE);
    for c in 0..w {
        g.set(c, 0, codes::OCCUPIED);
        g.set(c, h - 1, codes::OCCUPIED);
    }
    for r in 0..h {
        g.set(0, r, codes::OCCUPIED);
        g.set(w - 1, r, codes::OCCUPIED);
    }
    OrionPair {
        prior_path: PathBuf::from("open_room_prior.png"),
        truth_path: PathBuf::from("open_room.png"),
        prior: g.clone(),
        truth: g,
        origin: (-4.0, -4.0),
        start_markers: vec![vec![(10, 10)]],
        target_cells: vec![(50, 30)],
        cell_size: 0.4,
    }
}

/// Moves agent 0 to a fixed node.
struct GoTo(NodeKey);

impl Planner for GoTo {
    fn name(&self) -> &str {
        "goto"
    }
    fn rules(&self) -> StageRules {
        StageRules::ReferenceDualStage
    }
    fn needs_observations(&self) -> bool {
        false
    }
    fn decide(&mut self, _v: &TeamView, agents: &[usize]) -> anyhow::Result<Vec<Decision>> {
        Ok(agents.iter().map(|_| Decision { next: self.0, option: 0, logp: None, termination_logit: None }).collect())
    }
}

/// The geometric terms on the open room, counted by hand: the shortest 3×3 paths from (0, 0)
/// to (4, 2) are 2 diagonal and 2 straight steps in any order, covering the 9 nodes (i, j) with
/// 0 ≤ j ≤ 2 and j ≤ i ≤ j + 2; a diagonal step to (1, 1) shortens the 5×5 distance from
/// 2·8.94 (two knight's moves) to 8.94 + 4, and brings the target into sight (rapid
/// convergence); the room was seen whole at reset, so nothing new is observed.
#[test]
fn reward_terms_on_a_hand_built_room() {
    let pair = open_room();
    let mut ep = GraphEpisode::new(&pair, 1, EpisodeConfig::default()).unwrap();
    assert_eq!(ep.belief.targets[0], (4, 2));
    let mut rt = RewardTracker::new(&ep);
    let mut path = rt.optimal_path_nodes(0, (0, 0));
    path.sort_unstable();
    let mut want: Vec<NodeKey> = Vec::new();
    for j in 0..=2 {
        for i in j..=j + 2 {
            want.push((i, j));
        }
    }
    want.sort_unstable();
    assert_eq!(path, want);
    let pre = rt.before(&ep);
    ep.step(&mut GoTo((1, 1))).unwrap();
    assert_eq!(ep.positions[0], (1, 1));
    let r = rt.after(&ep, &pre)[0].expect("agent 0 acted");
    assert!((r.progress - (17.88 - 12.94) / 32.0).abs() < 1e-9, "progress {}", r.progress);
    assert_eq!(r.exploration, 0.0);
    assert_eq!(r.team, 0.0);
    assert_eq!(r.rapid, 20.0, "the target at 12.6 m is in sight after the move");
    assert_eq!(r.discovery, 0.0, "finding one's own target pays nothing");
    assert!((r.total() - (-0.4 + 4.94 / 32.0 + 20.0)).abs() < 1e-9);
}

fn fixture_policy() -> Arc<PolicyNet> {
    Arc::new(PolicyNet::load(nn_common::policy_safetensors()).unwrap())
}

fn training_episode(img: &str, steps: usize) -> GraphEpisode {
    let maps = nn_common::orion_maps();
    let pair = load_orion_pair(
        &maps.join("maps_priori").join(format!("{img}.png")),
        &maps.join("maps_GT").join(format!("{img}.png")),
        3,
    )
    .unwrap();
    GraphEpisode::new(&pair, 3, EpisodeConfig { max_steps: steps, seed: 5, ..Default::default() }).unwrap()
}

/// A whole rollout: the progress terms of each agent telescope to its total ground-truth
/// progress, transitions chain (each one's next state is the agent's next decision state), and
/// the finish bonus is paid only on success.
#[test]
fn rollout_transitions_chain_and_rewards_add_up() {
    let mut ep = training_episode("img_1", 12);
    let out = rollout(&mut ep, fixture_policy(), 3).unwrap();
    assert!(!out.transitions.is_empty());
    for t in &out.transitions {
        assert!(t.reward.is_finite());
        assert!(t.action < t.s.obs.current_edge.len().max(1));
        assert_eq!(t.s.critic.slots.len(), 25);
        assert_eq!(t.s.critic.agent_indices.len(), 3);
        assert_eq!(t.done, t.next.is_none(), "a transition bootstraps unless its agent is done");
        if let Some(n) = &t.next {
            assert_eq!(n.obs.prev_option, t.option, "the next state holds the option chosen");
        }
    }
    // Chaining: a transition's next state is the same object as a later transition's state.
    let chained = out
        .transitions
        .iter()
        .filter_map(|t| t.next.as_ref())
        .filter(|n| out.transitions.iter().any(|u| Arc::ptr_eq(&u.s, n)))
        .count();
    let with_next = out.transitions.iter().filter(|t| t.next.is_some()).count();
    assert!(with_next - chained <= 3, "only the step limit leaves unmatched next states");
    assert_eq!(out.terms.finish > 0.0, out.result.success);
    assert!((out.terms.step - (-0.4) * out.transitions.len() as f64).abs() < 1e-6);
}

/// Same weights, critic states from a real rollout: the trainable critic equals the inference
/// critic for both options.
#[test]
fn trainable_critic_equals_inference_critic() {
    let mut ep = training_episode("img_1", 4);
    let out = rollout(&mut ep, fixture_policy(), 1).unwrap();
    let states: Vec<_> = out.transitions.iter().take(6).map(|t| &t.s.critic).collect();
    let q = QNet::load(nn_common::policy_pth(), "q_net1_model").unwrap();
    let sd = read_state_dict(&nn_common::policy_pth(), Some("q_net1_model")).unwrap();
    let p = Params::from_state_dict_specs(&sd, Path::new("q1"), &QNet::specs(), "QNet").unwrap();
    let qb = QBatch::new(&states).unwrap();
    let h = q_encode(&p, &qb).unwrap();
    let mut worst = 0f32;
    for opt in [0u8, 1] {
        let t = q_head(&p, &qb, &h, &vec![opt; states.len()]).unwrap().to_vec2::<f32>().unwrap();
        for (i, s) in states.iter().enumerate() {
            let r = q.forward(&s.qnet_input(opt)).unwrap();
            for (a, b) in t[i].iter().zip(&r) {
                worst = worst.max((a - b).abs());
            }
        }
    }
    println!("trainable vs inference critic: {worst:.2e}");
    assert!(worst <= 1e-5, "{worst:e}");
}

/// The termination loss pairs each sample's log-likelihood with its own advantage; the
/// reference's broadcast gives −mean(log p)·mean(A) instead.
#[test]
fn termination_loss_is_per_sample() {
    use candle_core::{Device, Tensor};
    let d = Device::Cpu;
    let logit = Tensor::new(&[[1.0f32], [-2.0]], &d).unwrap();
    let is_term = Tensor::new(&[[1.0f32], [0.0]], &d).unwrap();
    let adv = Tensor::new(&[[3.0f32], [-1.0]], &d).unwrap();
    let got = termination_loss(&logit, &is_term, &adv).unwrap().to_scalar::<f32>().unwrap() as f64;
    let ls = |x: f64| -(1.0 + (-x).exp()).ln();
    let (lp0, lp1) = (ls(1.0), ls(2.0)); // sample 0 terminated (σ(1)); sample 1 did not (σ(2))
    let per_sample = -(lp0 * 3.0 + lp1 * -1.0) / 2.0;
    let broadcast = -((lp0 + lp1) / 2.0) * ((3.0 - 1.0) / 2.0);
    assert!((got - per_sample).abs() < 1e-6, "{got} vs {per_sample}");
    assert!((got - broadcast).abs() > 0.1, "the broadcast form would give {broadcast}");
}

/// The critic learns: Adam on the squared error of Q(s, a) against fixed targets (the
/// transitions' rewards scaled up) drives it down on a tiny batch.
#[test]
fn critic_loss_decreases_on_a_tiny_batch() {
    use candle_core::{Device, Tensor, D};
    let mut ep = training_episode("img_1", 6);
    let out = rollout(&mut ep, fixture_policy(), 2).unwrap();
    let batch: Vec<_> = out.transitions.iter().take(8).collect();
    let states: Vec<_> = batch.iter().map(|t| &t.s.critic).collect();
    let qb = QBatch::new(&states).unwrap();
    let p = qnet_init(3).unwrap();
    let mut adam = orion_sim::train::Adam::new(1e-3, &p.vars).unwrap();
    let b = batch.len();
    let y: Vec<f32> = batch.iter().enumerate().map(|(i, t)| 5.0 * t.reward + i as f32).collect();
    let y = Tensor::from_vec(y, b, &Device::Cpu).unwrap();
    let mut onehot = vec![0f32; b * 25];
    for (i, t) in batch.iter().enumerate() {
        onehot[i * 25 + t.action] = 1.0;
    }
    let onehot = Tensor::from_vec(onehot, (b, 25), &Device::Cpu).unwrap();
    let prev: Vec<u8> = batch.iter().map(|t| t.s.obs.prev_option).collect();
    let mut losses = Vec::new();
    for _ in 0..25 {
        let h = q_encode(&p, &qb).unwrap();
        let q = q_head(&p, &qb, &h, &prev).unwrap();
        let qa = (q * &onehot).unwrap().sum(D::Minus1).unwrap();
        let loss = (qa - &y).unwrap().sqr().unwrap().mean_all().unwrap();
        losses.push(loss.to_scalar::<f32>().unwrap());
        let g = loss.backward().unwrap();
        // every critic parameter the forward uses gets a gradient
        let missing: Vec<&String> =
            p.vars.iter().filter(|(_, v)| g.get(v.as_tensor()).is_none()).map(|(k, _)| k).collect();
        assert!(missing.is_empty(), "no gradient for {missing:?}");
        adam.step(&p.vars, &g, Some(20000.0)).unwrap();
    }
    println!("critic MSE {:.3} → {:.3}", losses[0], losses[losses.len() - 1]);
    assert!(losses.iter().all(|l| l.is_finite()));
    assert!(*losses.last().unwrap() < 0.2 * losses[0], "{losses:?}");
}

/// A learner update on a real batch gives finite losses, moves the temperature and copies the
/// targets on schedule.
#[test]
fn learner_update_is_finite_and_copies_targets() {
    let mut ep = training_episode("img_1", 6);
    let out = rollout(&mut ep, fixture_policy(), 2).unwrap();
    let batch: Vec<_> = out.transitions.iter().take(4).collect();
    let policy = Params::from_state_dict(
        &read_state_dict(&nn_common::policy_safetensors(), None).unwrap(),
        &nn_common::policy_safetensors(),
    )
    .unwrap();
    let cfg = SacConfig { target_every: 2, ..Default::default() };
    let mut l = Learner::new(policy, 9, &cfg).unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let a0 = l.alpha().unwrap();
    assert!((a0 - (-2f64).exp()).abs() < 1e-6);
    let same = |a: &Params, b: &Params| {
        a.vars.iter().all(|(k, v)| {
            v.as_tensor().flatten_all().unwrap().to_vec1::<f32>().unwrap()
                == b.vars[k].as_tensor().flatten_all().unwrap().to_vec1::<f32>().unwrap()
        })
    };
    let s = l.update(&batch, &cfg, &pool).unwrap();
    for v in [s.q1, s.q2, s.policy, s.termination, s.entropy, s.target] {
        assert!(v.is_finite(), "{s:?}");
    }
    assert!(!same(&l.q1, &l.t1), "targets lag the critic between copies");
    l.update(&batch, &cfg, &pool).unwrap();
    assert!(same(&l.q1, &l.t1) && same(&l.q2, &l.t2), "hard copy after target_every updates");
    assert_ne!(l.alpha().unwrap(), a0, "the temperature is learned");
}

fn tiny_sac_config(dir: &Path, episodes: usize) -> PathBuf {
    let maps = nn_common::orion_maps();
    let cfg = format!(
        r#"seed = 4
prior_dir = "{p}"
truth_dir = "{t}"
agents = [3]
held_out = 2
max_steps = 5
stage = "sac"
[sac]
episodes = {episodes}
episodes_per_round = 2
replay_size = 40
min_replay = 6
batch = 3
updates_per_episode = 1
lr = 1e-4
target_every = 2
[eval]
every = 0
[checkpoint]
every = 1
"#,
        p = maps.join("maps_priori").display(),
        t = maps.join("maps_GT").display()
    );
    let path = dir.join("tiny_sac.toml");
    std::fs::write(&path, cfg).unwrap();
    path
}

fn tempdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("orion_sac_{tag}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn tensors(path: &Path) -> Vec<(String, Vec<f32>)> {
    let all = candle_core::safetensors::load(path, &candle_core::Device::Cpu).unwrap();
    let mut v: Vec<(String, Vec<f32>)> = all
        .iter()
        .filter(|(_, t)| t.dtype() == candle_core::DType::F32)
        .map(|(k, t)| (k.clone(), t.flatten_all().unwrap().to_vec1::<f32>().unwrap()))
        .collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

fn sac_run(cfg: &Path, out: &Path, resume: bool, rounds: Option<usize>, threads: usize) {
    let c = TrainConfig::load(cfg).unwrap();
    let mut t = if resume {
        SacTrainer::resume(c, cfg, out, threads).unwrap()
    } else {
        SacTrainer::new(c, cfg, out, threads).unwrap()
    };
    t.run(Budget { rounds, wall_s: None }, &indicatif::ProgressBar::hidden()).unwrap();
}

/// Interrupted after one round and resumed, a tiny SAC run ends with the same policy, critics,
/// targets, temperature and optimiser states as the uninterrupted run (on another thread
/// count), and its log holds finite losses.
#[test]
fn sac_resume_equals_uninterrupted_run() {
    let d = tempdir("resume");
    let cfg = tiny_sac_config(&d, 6);
    let (a, b) = (d.join("a"), d.join("b"));
    sac_run(&cfg, &a, false, None, 2);
    sac_run(&cfg, &b, false, Some(1), 1);
    sac_run(&cfg, &b, true, None, 1);
    let (ta, tb) = (tensors(&a.join(SAC_CHECKPOINT)), tensors(&b.join(SAC_CHECKPOINT)));
    assert!(ta.iter().any(|(k, _)| k.starts_with("target_q_net1_model.")));
    assert_eq!(ta.len(), tb.len());
    for ((ka, va), (kb, vb)) in ta.iter().zip(&tb) {
        assert_eq!(ka, kb);
        assert_eq!(va, vb, "{ka} differs after resume");
    }
    assert_eq!(tensors(&a.join(POLICY)), tensors(&b.join(POLICY)));
    let log = std::fs::read_to_string(a.join("metrics.jsonl")).unwrap();
    let rounds: Vec<serde_json::Value> = log
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|v| v["kind"] == "sac_round")
        .collect();
    assert_eq!(rounds.len(), 3);
    let updated: Vec<&serde_json::Value> = rounds.iter().filter(|r| r["updates"].as_u64() > Some(0)).collect();
    assert!(!updated.is_empty(), "the replay filled and updates ran");
    for r in updated {
        for k in ["loss_q1", "loss_q2", "loss_policy", "loss_termination", "alpha", "entropy"] {
            assert!(r[k].as_f64().is_some_and(f64::is_finite), "{k} in {r}");
        }
    }
    // The run's policy loads in the inference network, from the bare file and from the
    // checkpoint's `policy_model` entry alike.
    let bare = PolicyNet::load(a.join(POLICY)).unwrap();
    let from_ck = PolicyNet::load(a.join(SAC_CHECKPOINT)).unwrap();
    let o: orion_sim::observe::Observation = serde_json::from_str(
        &std::fs::read_to_string(nn_common::fixtures().join("train_img_1_3agents_step0_agent0.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(bare.try_forward(&o).unwrap().logp, from_ck.try_forward(&o).unwrap().logp);
    // The curves of an option-critic run.
    let png = d.join("sac_curves.png");
    let out = bin().args(["plot", &a.display().to_string(), "-o", &png.display().to_string()]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(std::fs::metadata(&png).unwrap().len() > 10_000);
    let _ = std::fs::remove_dir_all(&d);
}

fn bin() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_orion-sim"))
}

/// A bad `[sac]` field, or resuming an imitation run as an option-critic one, is one line
/// naming the file and the field, exit 2.
#[test]
fn bad_sac_config_is_one_line_and_exit_2() {
    let d = tempdir("bad");
    let good = std::fs::read_to_string(tiny_sac_config(&d, 2)).unwrap();
    for (from, to, needle) in [
        ("batch = 3", "batch = 0", "sac.batch"),
        ("min_replay = 6", "min_replay = 400", "sac.min_replay"),
        ("lr = 1e-4", "lr = 2.0", "sac.lr"),
        ("replay_size = 40", "replay_size = 5000000", "sac.replay_size"),
        ("target_every = 2", "target_every = 0", "sac.target_every"),
        ("stage = \"sac\"", "stage = \"ppo\"", "stage"),
    ] {
        assert!(good.contains(from), "{from}");
        let p = d.join("bad.toml");
        std::fs::write(&p, good.replace(from, to)).unwrap();
        let out = bin()
            .args(["train", &p.display().to_string(), "--out", &d.join("x").display().to_string()])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{to}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(err.contains("bad.toml") && err.contains(needle), "{needle}: {err}");
    }
    // An imitation run folder cannot be resumed with stage = "sac".
    let dagger = d.join("dagger.toml");
    std::fs::write(&dagger, good.replace("stage = \"sac\"", "stage = \"dagger\"").replace("[sac]", "[sac]\n")).unwrap();
    let run = d.join("dagger_run");
    let c = TrainConfig::load(&dagger).unwrap();
    let mut t = orion_sim::train::Trainer::new(c, &dagger, &run, 1).unwrap();
    t.run(Budget { rounds: Some(0), wall_s: None }, &indicatif::ProgressBar::hidden()).unwrap();
    let sac_cfg = d.join("tiny_sac.toml");
    let out =
        bin().args(["train", &sac_cfg.display().to_string(), "--resume", &run.display().to_string()]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    let _ = std::fs::remove_dir_all(&d);
}
