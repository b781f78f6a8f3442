//! `orion-sim train`: exact resume, thread-count independence, checkpoint loading, bad input.

mod nn_common;

use std::path::{Path, PathBuf};
use std::process::Command;

use orion_sim::nn::{read_state_dict, PolicyNet};
use orion_sim::train::{Budget, TrainConfig, Trainer, CHECKPOINT, POLICY};

fn maps() -> PathBuf {
    nn_common::orion_maps()
}

/// A tiny run: short episodes on training maps, a few gradient steps per round.
fn tiny_config(dir: &Path, rounds: usize) -> PathBuf {
    tiny_config_with(dir, rounds, "")
}

/// [`tiny_config`] with extra `[dagger]` lines.
fn tiny_config_with(dir: &Path, rounds: usize, dagger_extra: &str) -> PathBuf {
    let cfg = format!(
        r#"seed = 11
prior_dir = "{p}"
truth_dir = "{t}"
agents = [3]
held_out = 2
max_steps = 10
[dagger]
iterations = {rounds}
episodes_per_iteration = 2
beta0 = 0.6
beta_decay = 0.5
dataset_cap = 40
grad_steps = 2
batch = 3
lr = 1e-3
{dagger_extra}
[eval]
every = 0
[checkpoint]
every = 1
"#,
        p = maps().join("maps_priori").display(),
        t = maps().join("maps_GT").display()
    );
    let path = dir.join("tiny.toml");
    std::fs::write(&path, cfg).unwrap();
    path
}

fn weights(dir: &Path) -> Vec<(String, Vec<f32>)> {
    let sd = read_state_dict(&dir.join(POLICY), None).unwrap();
    let mut v: Vec<(String, Vec<f32>)> =
        sd.tensors.iter().map(|(k, t)| (k.clone(), t.flatten_all().unwrap().to_vec1::<f32>().unwrap())).collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

fn run(cfg_path: &Path, out: &Path, resume: bool, budget: Budget, threads: usize) {
    let cfg = TrainConfig::load(cfg_path).unwrap();
    let mut t = if resume {
        Trainer::resume(cfg, cfg_path, out, threads).unwrap()
    } else {
        Trainer::new(cfg, cfg_path, out, threads).unwrap()
    };
    t.run(budget, &indicatif::ProgressBar::hidden()).unwrap();
}

/// With a decaying learning rate and a weight average, a stopped and resumed run still ends
/// exactly where the uninterrupted one does; the shipped policy is the average (not the
/// trained parameters), and the learning rate logged per round follows the schedule.
#[test]
fn resume_is_exact_with_lr_decay_and_weight_average() {
    let tmp = tempdir("resume-ema");
    let cfg = tiny_config_with(&tmp, 3, "lr_half_life = 1\nlr_min = 1e-4\nema = 0.5");
    let (a, b) = (tmp.join("a"), tmp.join("b"));
    run(&cfg, &a, false, Budget::default(), 2);
    run(&cfg, &b, false, Budget { rounds: Some(1), wall_s: None }, 1);
    run(&cfg, &b, true, Budget::default(), 2);
    assert!(weights(&a) == weights(&b), "resumed run ended with other weights than the uninterrupted one");
    let ck = read_state_dict(&a.join(CHECKPOINT), Some("policy_model")).unwrap();
    let ema = read_state_dict(&a.join(CHECKPOINT), Some("policy_ema")).unwrap();
    assert_eq!(ema.entry.as_deref(), Some("policy_ema"));
    let name = "pointer.w_query";
    let trained = ck.tensors[name].flatten_all().unwrap().to_vec1::<f32>().unwrap();
    let averaged = ema.tensors[name].flatten_all().unwrap().to_vec1::<f32>().unwrap();
    assert_ne!(trained, averaged, "the average should lag the trained parameters");
    let shipped = weights(&a).into_iter().find(|(k, _)| k == name).unwrap().1;
    assert_eq!(shipped, averaged, "policy.safetensors must be the weight average");
    let lrs: Vec<f64> = std::fs::read_to_string(a.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter(|v| v["kind"] == "round")
        .map(|v| v["lr"].as_f64().unwrap())
        .collect();
    assert_eq!(lrs, vec![1e-3, 5e-4, 2.5e-4]);
}

/// Three rounds straight, against one round, a stop, and a resume for the other two (on
/// another thread count): the final weights are bit-identical, and they moved from the init.
#[test]
fn resumed_run_equals_uninterrupted_run() {
    let tmp = tempdir("resume");
    let cfg = tiny_config(&tmp, 3);
    let (a, b) = (tmp.join("a"), tmp.join("b"));
    run(&cfg, &a, false, Budget::default(), 2);
    run(&cfg, &b, false, Budget { rounds: Some(1), wall_s: None }, 2);
    let mid = weights(&b);
    run(&cfg, &b, true, Budget::default(), 1);
    let (wa, wb) = (weights(&a), weights(&b));
    assert_eq!(wa.len(), 184);
    assert!(wa == wb, "resumed run ended with other weights than the uninterrupted one");
    assert!(mid != wb, "the resumed rounds changed nothing");
    // Both files load into the inference network; the checkpoint through its policy_model entry.
    PolicyNet::load(a.join(POLICY)).unwrap();
    PolicyNet::load(a.join(CHECKPOINT)).unwrap();
    let lines = std::fs::read_to_string(b.join("metrics.jsonl")).unwrap();
    assert_eq!(lines.lines().filter(|l| l.contains("\"kind\":\"round\"")).count(), 3, "{lines}");
}

fn tempdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("orion-train-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_orion-sim"))
}

fn expect_exit2(args: &[&str], needle: &str) {
    let out = bin().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "args {args:?}: stderr {err}");
    assert_eq!(err.trim().lines().count(), 1, "one line expected: {err}");
    assert!(err.contains(needle), "expected `{needle}` in: {err}");
}

#[test]
fn bad_training_input_is_one_line_and_exit_2() {
    let tmp = tempdir("bad");
    let good = std::fs::read_to_string(tiny_config(&tmp, 1)).unwrap();
    let cases = [
        ("lr = 1e-3", "lr = -1", "dagger.lr"),
        ("agents = [3]", "agents = [0]", "agents"),
        ("batch = 3", "batch = 0", "dagger.batch"),
        ("every = 1", "every = 1\nbogus = 2", "bogus"),
        ("max_steps = 10", "max_steps = \"ten\"", "max_steps"),
        ("lr = 1e-3", "lr = 1e-3\nexpert = \"oracle\"", "dagger.expert"),
        ("max_steps = 10", "max_steps = 10\ninit = \"/nonexistent/w.safetensors\"", "init"),
    ];
    for (i, (from, to, needle)) in cases.iter().enumerate() {
        let p = tmp.join(format!("bad{i}.toml"));
        std::fs::write(&p, good.replacen(from, to, 1)).unwrap();
        let out = tmp.join(format!("out{i}"));
        expect_exit2(&["train", p.to_str().unwrap(), "--out", out.to_str().unwrap()], needle);
    }
    let p = tmp.join("nomaps.toml");
    std::fs::write(&p, good.replace(&maps().join("maps_GT").display().to_string(), "/nonexistent/maps")).unwrap();
    expect_exit2(&["train", p.to_str().unwrap()], "truth_dir");
    expect_exit2(&["train", tmp.join("missing.toml").to_str().unwrap()], "missing.toml");
    let cfg = tmp.join("tiny.toml");
    expect_exit2(&["train", cfg.to_str().unwrap(), "--resume", tmp.join("norun").to_str().unwrap()], "state.json");
}

/// A checkpoint of another architecture (a QNet-sized tensor set, or a truncated file) is
/// refused with one line naming the file.
#[test]
fn checkpoint_of_another_architecture_is_refused() {
    let tmp = tempdir("arch");
    let mut t = std::collections::HashMap::new();
    t.insert(
        "policy_model.initial_embedding.weight".to_string(),
        candle_core::Tensor::zeros((64, 9), candle_core::DType::F32, &candle_core::Device::Cpu).unwrap(),
    );
    let p = tmp.join("other.safetensors");
    candle_core::safetensors::save(&t, &p).unwrap();
    let err = PolicyNet::load(&p).unwrap_err().to_string();
    assert!(err.contains("other.safetensors") && err.contains("PolicyNet"), "{err}");
    let (pd, td) = (maps().join("maps_priori_test_new_3"), maps().join("maps_GT_test_new_3"));
    expect_exit2(
        &[
            "eval",
            "--prior-dir",
            pd.to_str().unwrap(),
            "--truth-dir",
            td.to_str().unwrap(),
            "--agents",
            "3",
            "--maps",
            "img_0",
            "--planner",
            "orion",
            "--weights",
            p.to_str().unwrap(),
        ],
        "other.safetensors",
    );
}

/// `init` starts a fresh run from the given weights: with no gradient steps the run's policy
/// is bit for bit the given file; a resumed run ignores `init` (it is not a data field).
#[test]
fn init_starts_a_fresh_run_from_given_weights() {
    let tmp = tempdir("init");
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("weights/orion.safetensors");
    let good = std::fs::read_to_string(tiny_config_with(&tmp, 1, "expert = \"belief\"")).unwrap();
    let cfg = tmp.join("init.toml");
    std::fs::write(
        &cfg,
        good.replacen("max_steps = 10", &format!("max_steps = 10\ninit = \"{}\"", shipped.display()), 1).replacen(
            "grad_steps = 2",
            "grad_steps = 0",
            1,
        ),
    )
    .unwrap();
    let out = tmp.join("run");
    run(&cfg, &out, false, Budget::default(), 1);
    let given = {
        let sd = read_state_dict(&shipped, None).unwrap();
        let mut v: Vec<(String, Vec<f32>)> =
            sd.tensors.iter().map(|(k, t)| (k.clone(), t.flatten_all().unwrap().to_vec1::<f32>().unwrap())).collect();
        v.sort_by(|a, b| a.0.cmp(&b.0));
        v
    };
    assert_eq!(weights(&out), given);
    // The belief expert's rollouts produced labelled samples.
    let metrics = std::fs::read_to_string(out.join("metrics.jsonl")).unwrap();
    assert!(metrics.contains("\"kind\":\"round\""), "{metrics}");
    // Resuming with another `init` is allowed (only the checkpoint counts).
    let cfg2 = tmp.join("init2.toml");
    std::fs::write(
        &cfg2,
        std::fs::read_to_string(&cfg).unwrap().replace(&shipped.display().to_string(), cfg.to_str().unwrap()),
    )
    .unwrap();
    let text = std::fs::read_to_string(&cfg2).unwrap().replacen("iterations = 1", "iterations = 2", 1);
    std::fs::write(&cfg2, text).unwrap();
    run(&cfg2, &out, true, Budget::default(), 1);
    assert_eq!(weights(&out), given);
}
