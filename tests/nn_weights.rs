//! Checkpoint loading: both formats, strict names/shapes, one clear error for bad files.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use candle_core::{DType, Device, Tensor};
use orion_sim::nn::{read_state_dict, PolicyNet, QNet};

mod nn_common;
use nn_common::fixtures;

fn pth() -> PathBuf {
    fixtures().join("policy_random_seed1155.pth")
}

/// Made from the `.pth` at test time (only the `.pth` ships in tests/data).
fn st() -> PathBuf {
    nn_common::policy_safetensors()
}

/// FNV-1a (64 bit) of a file's bytes.
fn fnv1a(path: &Path) -> u64 {
    std::fs::read(path)
        .unwrap()
        .iter()
        .fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ *b as u64).wrapping_mul(0x100_0000_01b3))
}

/// The reference's `policy_random_seed1155.safetensors` (11,432,228 bytes, written next to the
/// `.pth` by the fixture generator; SHA-256 5fb12572…7be58ea1) has this FNV-1a digest. The
/// file made from the `.pth` here is byte for byte that file: the `.pth` reader and the
/// safetensors writer reproduce what the reference wrote.
const REFERENCE_SAFETENSORS_FNV1A: u64 = 0xd5c9_5565_1107_b1d6;

#[test]
fn safetensors_made_from_the_pth_is_the_reference_file() {
    let p = st();
    assert_eq!(std::fs::metadata(&p).unwrap().len(), 11_432_228);
    assert_eq!(fnv1a(&p), REFERENCE_SAFETENSORS_FNV1A, "{} differs from the reference's .safetensors", p.display());
}

/// A fresh scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("orion_nn_{}_{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn policy_tensors() -> HashMap<String, Tensor> {
    read_state_dict(&st(), None).unwrap().tensors
}

fn save(tensors: &HashMap<String, Tensor>, path: &Path) {
    candle_core::safetensors::save(tensors, path).unwrap();
}

fn load_err(path: &Path) -> String {
    // (Not `expect_err`: its message would print the whole network.)
    let Err(e) = PolicyNet::load(path) else { panic!("loading {} must fail", path.display()) };
    assert_eq!(e.path, path, "the error names the file");
    let msg = e.to_string();
    assert!(msg.contains(&path.display().to_string()), "{msg}");
    assert!(!msg.contains('\n'), "one-line error: {msg}");
    msg
}

#[test]
fn both_formats_load_the_same_weights() {
    let a = read_state_dict(&pth(), Some("policy_model")).unwrap();
    let b = read_state_dict(&st(), None).unwrap();
    assert_eq!(a.entry.as_deref(), Some("policy_model"));
    assert_eq!(a.tensors.len(), 184);
    assert_eq!(b.tensors.len(), 184);
    assert_eq!(a.parameter_count(), 2_852_803);
    for (k, t) in &a.tensors {
        let u = &b.tensors[k];
        assert_eq!(t.dims(), u.dims(), "{k}");
        let d = (t - u).unwrap().abs().unwrap().flatten_all().unwrap().max(0).unwrap().to_scalar::<f32>().unwrap();
        assert_eq!(d, 0.0, "{k} differs between .pth and .safetensors");
    }
}

#[test]
fn truncated_files_give_one_clear_error() {
    let dir = scratch("trunc");
    for (src, name) in [(pth(), "cut.pth"), (st(), "cut.safetensors")] {
        let bytes = std::fs::read(&src).unwrap();
        for frac in [0.0, 0.01, 0.5, 0.999] {
            let p = dir.join(name);
            std::fs::write(&p, &bytes[..(bytes.len() as f64 * frac) as usize]).unwrap();
            let msg = load_err(&p);
            assert!(msg.contains("not a readable"), "{msg}");
        }
    }
    // garbage with no telling extension
    let p = dir.join("garbage.bin");
    std::fs::write(&p, b"this is not a checkpoint at all").unwrap();
    load_err(&p);
    assert!(load_err(&dir.join("absent.pth")).contains("does not exist"));
}

#[test]
fn qnet_state_dict_is_rejected_as_policy() {
    let dir = scratch("qnet");
    let q = read_state_dict(&pth(), Some("q_net1_model")).unwrap();
    assert_eq!(q.tensors.len(), 103);
    assert_eq!(q.parameter_count(), 1_617_025);
    let p = dir.join("qnet.safetensors");
    save(&q.tensors, &p);
    let msg = load_err(&p);
    assert!(msg.contains("not a PolicyNet"), "{msg}");
    assert!(msg.contains("missing") && msg.contains("unexpected"), "{msg}");
    assert!(msg.contains("agent_decoder"), "{msg}");
}

#[test]
fn missing_key_is_named() {
    let dir = scratch("missing");
    let mut t = policy_tensors();
    t.remove("pointer.w_key").unwrap();
    let p = dir.join("missing.safetensors");
    save(&t, &p);
    let msg = load_err(&p);
    assert!(msg.contains("1 missing: pointer.w_key"), "{msg}");
}

#[test]
fn wrong_shape_and_unexpected_tensors_are_listed_together() {
    let dir = scratch("shape");
    let mut t = policy_tensors();
    let name = "decoder.layers.0.feedForward.0.weight";
    t.insert(name.into(), Tensor::zeros((512, 64), DType::F32, &Device::Cpu).unwrap());
    t.insert("extra.head.weight".into(), Tensor::zeros(3, DType::F32, &Device::Cpu).unwrap());
    let p = dir.join("shape.safetensors");
    save(&t, &p);
    let msg = load_err(&p);
    assert!(msg.contains(&format!("{name} is [512, 64], expected [512, 128]")), "{msg}");
    assert!(msg.contains("1 unexpected: extra.head.weight"), "{msg}");
}

#[test]
fn option_selector_is_optional_and_ignored() {
    let dir = scratch("optsel");
    let mut t = policy_tensors();
    t.retain(|k, _| !k.starts_with("option_selector."));
    assert_eq!(t.len(), 180);
    let p = dir.join("no_selector.safetensors");
    save(&t, &p);
    PolicyNet::load(&p).unwrap();
}

#[test]
fn qnet_loads_strictly() {
    QNet::load(pth(), "q_net1_model").unwrap();
    QNet::load(pth(), "q_net2_model").unwrap();
    let e = QNet::load(st(), "q_net1_model").unwrap_err().to_string();
    assert!(e.contains("not a QNet") && e.contains("missing"), "{e}");
}

#[test]
fn non_float_tensor_is_rejected() {
    let dir = scratch("dtype");
    let mut t = policy_tensors();
    t.insert("pointer.w_key".into(), Tensor::zeros((128, 128), DType::U8, &Device::Cpu).unwrap());
    let p = dir.join("dtype.safetensors");
    save(&t, &p);
    assert!(load_err(&p).contains("dtype"));
}

/// `tests/data/nn_bare_state_dict.pth` is a bare state_dict written by
/// `torch.save({'initial_embedding.weight': randn(128, 9), 'initial_embedding.bias':
/// arange(128.), 'option_embedding1.weight': ones(2, 128)}, path)` (torch 2.15).
#[test]
fn bare_pth_state_dict_is_read_without_entry() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/nn_bare_state_dict.pth");
    let sd = read_state_dict(&p, Some("policy_model")).unwrap();
    assert_eq!(sd.entry, None);
    assert_eq!(sd.tensors.len(), 3);
    assert_eq!(sd.tensors["initial_embedding.weight"].dims(), &[128, 9]);
    let bias = sd.tensors["initial_embedding.bias"].to_vec1::<f32>().unwrap();
    assert_eq!(bias[5], 5.0);
    let msg = load_err(&p);
    assert!(msg.contains("missing"), "{msg}");
}

#[test]
fn non_finite_weights_are_refused_by_name() {
    let mut t = policy_tensors();
    // A weight the network reads (the option selector's are ignored), the same one every run
    // (not the first in the map's random iteration order).
    let name = t.keys().filter(|k| k.ends_with("weight") && !k.starts_with("option_selector.")).min().unwrap().clone();
    let shape = t[&name].dims().to_vec();
    t.insert(name.clone(), Tensor::full(f32::NAN, shape.as_slice(), &candle_core::Device::Cpu).unwrap());
    let p = scratch("nan").join("nan.safetensors");
    save(&t, &p);
    let msg = load_err(&p);
    assert!(msg.contains("1 with NaN or infinite values") && msg.contains(&name), "{msg}");
}
