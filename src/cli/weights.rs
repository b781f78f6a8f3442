//! `orion-sim inspect-weights FILE`: what a checkpoint holds and which network it fits.

use std::path::PathBuf;

use crate::nn::{read_state_dict, PolicyNet, QNet};

/// Summarise a checkpoint (.pth or .safetensors): tensor and parameter counts, the network
/// it matches (strict check), and the option-embedding norms.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The checkpoint file (.pth: torch.save dict or bare state_dict; .safetensors).
    pub file: PathBuf,
    /// Entry of a checkpoint dict to read (e.g. q_net1_model); bare state_dicts ignore it.
    #[arg(long, default_value = "policy_model")]
    pub entry: String,
}

/// Append one formatted line to the report buffer.
macro_rules! outln {
    ($buf:expr, $($arg:tt)*) => {{
        $buf.push_str(&format!($($arg)*));
        $buf.push('\n');
    }};
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let mut out = String::new();
    let sd = read_state_dict(&args.file, Some(&args.entry))?;
    outln!(out, "file: {}", args.file.display());
    outln!(out, "format: {:?}", sd.format);
    match &sd.entry {
        Some(e) => outln!(out, "entry: {e}"),
        None => outln!(out, "entry: (bare state_dict)"),
    }
    outln!(out, "tensors: {}", sd.tensors.len());
    outln!(out, "parameters: {}", sd.parameter_count());
    let groups: Vec<String> = sd.groups().iter().map(|(k, n)| format!("{k} ({n})")).collect();
    outln!(out, "modules: {}", groups.join(", "));
    let policy = PolicyNet::from_state_dict(&sd, &args.file);
    let qnet = QNet::from_state_dict(&sd, &args.file);
    match (&policy, &qnet) {
        (Ok(_), _) => outln!(out, "architecture: PolicyNet(9,128)"),
        (_, Ok(_)) => outln!(out, "architecture: QNet(9,128)"),
        (Err(p), Err(_)) => outln!(out, "architecture: unknown ({})", p.message),
    }
    let mut names: Vec<&String> = sd.tensors.keys().filter(|k| k.starts_with("option_embedding")).collect();
    names.sort();
    for name in names {
        let t = sd.f32(name)?;
        let rows = t.dim(0)?;
        let norms: Vec<String> = (0..rows)
            .map(|i| -> anyhow::Result<String> {
                let r = t.get(i)?;
                Ok(format!("{:.4}", r.sqr()?.sum_all()?.to_scalar::<f32>()?.sqrt()))
            })
            .collect::<anyhow::Result<_>>()?;
        outln!(out, "{name} row norms: [{}]", norms.join(", "));
    }
    // A closed pipe (`| head`) is not an error worth a panic.
    use std::io::Write;
    match std::io::stdout().lock().write_all(out.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}
