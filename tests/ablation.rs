//! The paper's network ablations: input transforms, training switches, evaluation flag.

mod nn_common;

use std::path::{Path, PathBuf};
use std::process::Command;

use orion_sim::nn::{read_state_dict, PolicyNet};
use orion_sim::observe::Observation;
use orion_sim::planner::Ablation;
use orion_sim::train::{Budget, TrainConfig, Trainer, POLICY};

fn fixture_obs() -> Observation {
    let p = nn_common::fixtures().join("train_img_1_3agents_step0_agent0.json");
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn ablation_names_parse_and_combine() {
    assert!(Ablation::parse("none").unwrap().is_none());
    let a = Ablation::parse("without-option,without-current").unwrap();
    assert!(a.without_option && a.without_current && !a.without_combined);
    assert_eq!(a.label(), "without-option+without-current");
    assert!(Ablation::parse("without-current,without-combined").unwrap_err().contains("no graph"));
    assert!(Ablation::parse("without-everything").unwrap_err().contains("available"));
}

/// Each transform removes exactly one source of information and keeps the move slots.
#[test]
fn ablations_remove_one_graph_and_keep_the_slots() {
    let o = fixture_obs();
    assert_ne!(o.node_inputs, o.navi_node_inputs, "the fixture's two graphs differ");
    let wc = Ablation { without_current: true, ..Default::default() }.applied(&o);
    assert_eq!((wc.navi_node_inputs.clone(), wc.navi_adj.clone()), (o.node_inputs.clone(), o.edge_adj.clone()));
    assert_eq!((wc.node_inputs.clone(), wc.edge_adj.clone()), (o.node_inputs.clone(), o.edge_adj.clone()));
    let wb = Ablation { without_combined: true, ..Default::default() }.applied(&o);
    assert_eq!((wb.node_inputs.clone(), wb.edge_adj.clone()), (o.navi_node_inputs.clone(), o.navi_adj.clone()));
    for x in [&wc, &wb] {
        assert_eq!(
            (&x.current_edge, &x.edge_padding_mask, &x.nodes),
            (&o.current_edge, &o.edge_padding_mask, &o.nodes)
        );
    }
    let mut o1 = o.clone();
    o1.prev_option = 1;
    assert_eq!(Ablation { without_option: true, ..Default::default() }.applied(&o1).prev_option, 0);
    // The network runs on every variant.
    let net = PolicyNet::load(nn_common::policy_safetensors()).unwrap();
    for x in [&wc, &wb] {
        let out = net.try_forward(x).unwrap();
        assert!(out.logp.iter().all(|v| v.is_finite()));
    }
}

fn maps() -> PathBuf {
    nn_common::orion_maps()
}

fn tempdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("orion-ablation-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A tiny DAgger run trained w/o option keeps both option embeddings at 0, so the option its
/// network carries changes nothing.
#[test]
fn training_without_option_leaves_the_option_inert() {
    let d = tempdir("train");
    let cfg = format!(
        r#"seed = 2
prior_dir = "{p}"
truth_dir = "{t}"
agents = [3]
held_out = 2
max_steps = 8
[ablation]
without_option = true
[dagger]
iterations = 2
episodes_per_iteration = 2
beta0 = 0.5
dataset_cap = 40
grad_steps = 2
batch = 3
lr = 1e-3
[eval]
every = 0
[checkpoint]
every = 1
"#,
        p = maps().join("maps_priori").display(),
        t = maps().join("maps_GT").display()
    );
    let path = d.join("wo_option.toml");
    std::fs::write(&path, cfg).unwrap();
    let c = TrainConfig::load(&path).unwrap();
    assert!(c.ablation.without_option);
    let out = d.join("run");
    let mut t = Trainer::new(c, &path, &out, 2).unwrap();
    t.run(Budget::default(), &indicatif::ProgressBar::hidden()).unwrap();
    let sd = read_state_dict(&out.join(POLICY), None).unwrap();
    for k in ["option_embedding1.weight", "option_embedding2.weight"] {
        let v = sd.tensors[k].flatten_all().unwrap().to_vec1::<f32>().unwrap();
        assert!(v.iter().all(|&x| x == 0.0), "{k} moved");
    }
    let net = PolicyNet::load(out.join(POLICY)).unwrap();
    let o0 = fixture_obs();
    let mut o1 = o0.clone();
    o1.prev_option = 1 - o0.prev_option;
    assert_eq!(net.try_forward(&o0).unwrap().logp, net.try_forward(&o1).unwrap().logp);
    let _ = std::fs::remove_dir_all(&d);
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_orion-sim"))
}

fn eval_args<'a>(test_maps: &'a Path, extra: &[&'a str]) -> Vec<String> {
    let mut v: Vec<String> = [
        "eval",
        "--prior-dir",
        &test_maps.join("maps_priori_test_new_3").display().to_string(),
        "--truth-dir",
        &test_maps.join("maps_GT_test_new_3").display().to_string(),
        "--agents",
        "3",
        "--maps",
        "img_0",
        "--max-steps",
        "4",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    v.extend(extra.iter().map(|s| s.to_string()));
    v
}

/// `eval --ablation` runs the shipped policy under the transform and labels the row; bad
/// uses are one line and exit 2.
#[test]
fn eval_ablation_flag() {
    let m = maps();
    let out = bin().args(eval_args(&m, &["--planner", "orion", "--ablation", "without-current"])).output().unwrap();
    let so = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(so.contains("orion-without-current"), "{so}");
    for (extra, needle) in [
        (vec!["--planner", "orion", "--ablation", "without-it"], "unknown ablation"),
        (vec!["--planner", "greedy", "--ablation", "without-option"], "orion only"),
        (vec!["--planner", "orion", "--ablation", "without-current,without-combined"], "no graph"),
    ] {
        let out = bin().args(eval_args(&m, &extra)).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{extra:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(err.contains("--ablation") && err.contains(needle), "{err}");
    }
}
