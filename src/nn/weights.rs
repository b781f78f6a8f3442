//! Checkpoint reading (PyTorch `.pth` zip-pickle and safetensors) and strict name/shape checks.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use candle_core::{DType, Device, Tensor};

use crate::error::{InputError, InputResult};

/// The on-disk format of a checkpoint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CheckpointFormat {
    /// `torch.save` zip archive (a state_dict, or a dict holding state_dicts).
    Pth,
    /// A safetensors file holding one state_dict.
    Safetensors,
}

/// A state_dict read from disk: tensor name → float32 tensor (CPU).
///
/// Why a plain map: the networks check it against their own expected layout
/// ([`TensorSpec`]) before taking anything out, so that a bad file yields one error listing
/// every problem instead of failing at the first lookup.
#[derive(Clone, Debug)]
pub struct StateDict {
    /// The tensors, by state_dict name.
    pub tensors: HashMap<String, Tensor>,
    /// Which entry of a checkpoint dict it came from (`None` for a bare state_dict).
    pub entry: Option<String>,
    /// The format the file was read as.
    pub format: CheckpointFormat,
}

/// One expected tensor: its state_dict name and shape.
#[derive(Clone, Debug)]
pub struct TensorSpec {
    pub name: String,
    pub shape: Vec<usize>,
}

impl TensorSpec {
    pub fn new(name: impl Into<String>, shape: &[usize]) -> Self {
        TensorSpec { name: name.into(), shape: shape.to_vec() }
    }
}

/// Guess the format from the extension, falling back to the file's first bytes
/// (a zip archive starts with `PK\x03\x04`).
pub fn detect_format(path: &Path) -> InputResult<CheckpointFormat> {
    match path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()) {
        Some(e) if e == "pth" || e == "pt" || e == "ckpt" => return Ok(CheckpointFormat::Pth),
        Some(e) if e == "safetensors" => return Ok(CheckpointFormat::Safetensors),
        _ => {}
    }
    use std::io::Read;
    let mut head = [0u8; 4];
    let mut f = std::fs::File::open(path).map_err(|e| InputError::new(path, format!("cannot open checkpoint: {e}")))?;
    let n = f.read(&mut head).map_err(|e| InputError::new(path, format!("cannot read checkpoint: {e}")))?;
    if n == 4 && &head == b"PK\x03\x04" {
        Ok(CheckpointFormat::Pth)
    } else {
        Ok(CheckpointFormat::Safetensors)
    }
}

/// Read a state_dict from `path`.
///
/// For a `.pth` holding a dict of state_dicts (the reference's training checkpoint), `entry`
/// selects one (e.g. `"policy_model"`); when the file has no such entry it is read as a bare
/// state_dict. A safetensors file holds a bare state_dict, or a training checkpoint whose
/// entries are name prefixes (`policy_model.<name>`), selected the same way.
/// Every failure (missing file, truncated archive, bad header) is an [`InputError`] naming the
/// file; a panic inside the third-party readers is caught and reported the same way.
pub fn read_state_dict(path: &Path, entry: Option<&str>) -> InputResult<StateDict> {
    if !path.exists() {
        return Err(InputError::new(path, "checkpoint file does not exist"));
    }
    let format = detect_format(path)?;
    let p = path.to_path_buf();
    let entry_owned = entry.map(str::to_owned);
    let result = std::panic::catch_unwind(move || match format {
        CheckpointFormat::Pth => read_pth(&p, entry_owned.as_deref()),
        CheckpointFormat::Safetensors => read_safetensors(&p).map(|t| select_entry(t, entry_owned.as_deref())),
    });
    let (tensors, entry) = match result {
        Ok(Ok(v)) => v,
        Ok(Err(msg)) => return Err(InputError::new(path, msg)),
        Err(_) => {
            return Err(InputError::new(path, "checkpoint reader failed on a malformed file"));
        }
    };
    Ok(StateDict { tensors, entry, format })
}

type Tensors = HashMap<String, Tensor>;

fn read_pth(path: &Path, entry: Option<&str>) -> Result<(Tensors, Option<String>), String> {
    use candle_core::pickle::PthTensors;
    let (pth, used) = match entry {
        Some(key) => match PthTensors::new(path, Some(key)) {
            Ok(p) => (p, Some(key.to_string())),
            Err(e) if e.to_string().contains("not found") => {
                (PthTensors::new(path, None).map_err(|e| pth_msg(&e))?, None)
            }
            Err(e) => return Err(pth_msg(&e)),
        },
        None => (PthTensors::new(path, None).map_err(|e| pth_msg(&e))?, None),
    };
    if pth.tensor_infos().is_empty() {
        return Err(match entry {
            Some(k) => format!("no tensors found (neither a `{k}` entry nor a bare state_dict)"),
            None => "no tensors found in the archive".to_string(),
        });
    }
    let mut out = HashMap::new();
    for name in pth.tensor_infos().keys() {
        let t = pth
            .get(name)
            .map_err(|e| format!("cannot read tensor `{name}`: {}", candle_msg(&e)))?
            .ok_or_else(|| format!("tensor `{name}` is listed but absent"))?;
        out.insert(name.clone(), t);
    }
    Ok((out, used))
}

/// A safetensors training checkpoint stores each entry's tensors as `<entry>.<name>`; with
/// `entry` given and present, that entry's tensors are returned with the prefix removed.
fn select_entry(t: Tensors, entry: Option<&str>) -> (Tensors, Option<String>) {
    let Some(e) = entry else { return (t, None) };
    let prefix = format!("{e}.");
    if !t.keys().any(|k| k.starts_with(&prefix)) {
        return (t, None);
    }
    let sel = t.into_iter().filter_map(|(k, v)| k.strip_prefix(&prefix).map(|n| (n.to_string(), v))).collect();
    (sel, Some(e.to_string()))
}

fn pth_msg(e: &candle_core::Error) -> String {
    format!("not a readable PyTorch checkpoint (torch.save zip archive): {}", candle_msg(e))
}

/// A candle error's message without the backtrace candle appends when `RUST_BACKTRACE` is set.
fn candle_msg(e: &candle_core::Error) -> String {
    e.to_string().lines().next().unwrap_or("").trim_end().to_string()
}

fn read_safetensors(path: &Path) -> Result<Tensors, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read checkpoint: {e}"))?;
    candle_core::safetensors::load_buffer(&bytes, &Device::Cpu)
        .map_err(|e| format!("not a readable safetensors file: {}", candle_msg(&e)))
}

impl StateDict {
    /// Total number of scalar parameters.
    pub fn parameter_count(&self) -> usize {
        self.tensors.values().map(|t| t.elem_count()).sum()
    }

    /// Check the names and shapes against `specs`, strictly: every spec must be present with
    /// its exact shape and a float dtype, and no other tensor may be present except those whose
    /// name starts with one of `ignored_prefixes`. All problems are gathered into one message.
    pub fn check(&self, specs: &[TensorSpec], ignored_prefixes: &[&str]) -> Result<(), String> {
        let mut missing = Vec::new();
        let mut misshaped = Vec::new();
        let mut nonfinite = Vec::new();
        for s in specs {
            match self.tensors.get(&s.name) {
                None => missing.push(s.name.clone()),
                Some(t) => {
                    if t.dims() != s.shape.as_slice() {
                        misshaped.push(format!("{} is {:?}, expected {:?}", s.name, t.dims(), s.shape));
                    } else if !matches!(t.dtype(), DType::F32 | DType::F16 | DType::BF16 | DType::F64) {
                        misshaped.push(format!("{} has dtype {:?}, expected a float type", s.name, t.dtype()));
                    } else {
                        let finite = t
                            .to_dtype(DType::F32)
                            .and_then(|x| x.flatten_all()?.to_vec1::<f32>())
                            .map(|v| v.iter().all(|x| x.is_finite()))
                            .unwrap_or(false);
                        if !finite {
                            nonfinite.push(s.name.clone());
                        }
                    }
                }
            }
        }
        let known: std::collections::HashSet<&str> = specs.iter().map(|s| s.name.as_str()).collect();
        let mut unexpected: Vec<String> = self
            .tensors
            .keys()
            .filter(|k| !known.contains(k.as_str()))
            .filter(|k| !ignored_prefixes.iter().any(|p| k.starts_with(p)))
            .cloned()
            .collect();
        unexpected.sort();
        missing.sort();
        misshaped.sort();
        nonfinite.sort();
        if missing.is_empty() && unexpected.is_empty() && misshaped.is_empty() && nonfinite.is_empty() {
            return Ok(());
        }
        let mut parts = Vec::new();
        if !missing.is_empty() {
            parts.push(format!("{} missing: {}", missing.len(), abbreviate(&missing)));
        }
        if !unexpected.is_empty() {
            parts.push(format!("{} unexpected: {}", unexpected.len(), abbreviate(&unexpected)));
        }
        if !misshaped.is_empty() {
            parts.push(format!("{} with wrong shape or dtype: {}", misshaped.len(), abbreviate(&misshaped)));
        }
        if !nonfinite.is_empty() {
            parts.push(format!("{} with NaN or infinite values: {}", nonfinite.len(), abbreviate(&nonfinite)));
        }
        Err(parts.join("; "))
    }

    /// Take one tensor as contiguous f32 (after [`StateDict::check`] succeeded).
    pub fn f32(&self, name: &str) -> candle_core::Result<Tensor> {
        let t = self.tensors.get(name).ok_or_else(|| candle_core::Error::Msg(format!("tensor {name} missing")))?;
        t.to_dtype(DType::F32)?.contiguous()
    }

    /// Tensor names grouped by their first dotted component, with counts (for summaries).
    pub fn groups(&self) -> BTreeMap<String, usize> {
        let mut g = BTreeMap::new();
        for k in self.tensors.keys() {
            let head = k.split('.').next().unwrap_or(k).to_string();
            *g.entry(head).or_insert(0) += 1;
        }
        g
    }
}

/// At most 8 names, then "… and N more", so that the one-line error stays readable.
fn abbreviate(names: &[String]) -> String {
    const SHOW: usize = 8;
    let mut s = names.iter().take(SHOW).cloned().collect::<Vec<_>>().join(", ");
    if names.len() > SHOW {
        s.push_str(&format!(", … and {} more", names.len() - SHOW));
    }
    s
}

/// The 12 tensors of one attention layer block (encoder or decoder) under `prefix`.
pub fn attention_layer_specs(prefix: &str, embed: usize, heads: usize, ff: usize) -> Vec<TensorSpec> {
    let hd = embed / heads;
    let p = |s: &str| format!("{prefix}.{s}");
    vec![
        TensorSpec::new(p("multiHeadAttention.w_query"), &[heads, embed, hd]),
        TensorSpec::new(p("multiHeadAttention.w_key"), &[heads, embed, hd]),
        TensorSpec::new(p("multiHeadAttention.w_value"), &[heads, embed, hd]),
        TensorSpec::new(p("multiHeadAttention.w_out"), &[heads, hd, embed]),
        TensorSpec::new(p("normalization1.normalizer.weight"), &[embed]),
        TensorSpec::new(p("normalization1.normalizer.bias"), &[embed]),
        TensorSpec::new(p("feedForward.0.weight"), &[ff, embed]),
        TensorSpec::new(p("feedForward.0.bias"), &[ff]),
        TensorSpec::new(p("feedForward.2.weight"), &[embed, ff]),
        TensorSpec::new(p("feedForward.2.bias"), &[embed]),
        TensorSpec::new(p("normalization2.normalizer.weight"), &[embed]),
        TensorSpec::new(p("normalization2.normalizer.bias"), &[embed]),
    ]
}

/// Linear layer `name` with PyTorch's (out, in) weight and (out) bias.
pub fn linear_specs(name: &str, input: usize, output: usize) -> Vec<TensorSpec> {
    vec![
        TensorSpec::new(format!("{name}.weight"), &[output, input]),
        TensorSpec::new(format!("{name}.bias"), &[output]),
    ]
}

/// Wrap a candle error raised while building a network from a checked state_dict.
pub(crate) fn build_error(path: &Path, e: candle_core::Error) -> InputError {
    InputError::new(path, format!("cannot build the network from the checkpoint: {}", candle_msg(&e)))
}
