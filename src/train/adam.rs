//! Adam with its state in the open (first and second moments, step count), so that a
//! checkpoint holds everything needed to continue exactly; global-norm gradient clipping.

use std::collections::BTreeMap;

use candle_core::backprop::GradStore;
use candle_core::{DType, Device, Result, Tensor, Var};

use crate::error::InputError;

/// PyTorch's Adam (no weight decay, no amsgrad): bias-corrected moments.
#[derive(Clone, Debug)]
pub struct Adam {
    pub lr: f64,
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    pub step: u64,
    /// Per parameter name: (m, v).
    pub moments: BTreeMap<String, (Tensor, Tensor)>,
}

impl Adam {
    pub fn new(lr: f64, vars: &BTreeMap<String, Var>) -> Result<Adam> {
        let mut moments = BTreeMap::new();
        for (k, v) in vars {
            moments.insert(k.clone(), (v.as_tensor().zeros_like()?, v.as_tensor().zeros_like()?));
        }
        Ok(Adam { lr, beta1: 0.9, beta2: 0.999, eps: 1e-8, step: 0, moments })
    }

    /// One update with the gradients in `grads`, clipped to `max_norm` (global L2 norm) when
    /// given. Parameters without a gradient are left as they are. Returns the norm before
    /// clipping.
    pub fn step(&mut self, vars: &BTreeMap<String, Var>, grads: &GradStore, max_norm: Option<f64>) -> Result<f64> {
        let mut sq = 0f64;
        let mut gs: Vec<(&String, &Var, Tensor)> = Vec::new();
        for (k, v) in vars {
            if let Some(g) = grads.get(v.as_tensor()) {
                sq += g.sqr()?.sum_all()?.to_scalar::<f32>()? as f64;
                gs.push((k, v, g.clone()));
            }
        }
        let norm = sq.sqrt();
        let scale = match max_norm {
            Some(m) if norm > m => m / (norm + 1e-6),
            _ => 1.0,
        };
        self.step += 1;
        let t = self.step as i32;
        let bc1 = 1.0 - self.beta1.powi(t);
        let bc2 = 1.0 - self.beta2.powi(t);
        for (k, v, g) in gs {
            // Detached: a gradient carries its backward graph (it was computed from the
            // variables), and moments built from it would chain every step's graph.
            let g = if scale != 1.0 { (g.detach() * scale)? } else { g.detach() };
            let (m, s) =
                self.moments.get_mut(k).ok_or_else(|| candle_core::Error::Msg(format!("no moments for {k}")))?;
            *m = ((&*m * self.beta1)? + (&g * (1.0 - self.beta1))?)?.detach();
            *s = ((&*s * self.beta2)? + (g.sqr()? * (1.0 - self.beta2))?)?.detach();
            let denom = ((s.clone() / bc2)?.sqrt()? + self.eps)?;
            let upd = ((m.clone() / bc1)? / denom)?;
            v.set(&(v.as_tensor().detach() - (upd * self.lr)?)?)?;
        }
        Ok(norm)
    }

    /// Writes the optimiser's state as checkpoint entries `{prefix}.exp_avg.<name>`,
    /// `{prefix}.exp_avg_sq.<name>` and `{prefix}.step` (the reference's Adam state_dict,
    /// flattened).
    pub fn export(&self, prefix: &str, t: &mut std::collections::HashMap<String, Tensor>) -> Result<()> {
        for (k, (m, s)) in &self.moments {
            t.insert(format!("{prefix}.exp_avg.{k}"), m.copy()?);
            t.insert(format!("{prefix}.exp_avg_sq.{k}"), s.copy()?);
        }
        t.insert(format!("{prefix}.step"), Tensor::new(&[self.step as i64], &Device::Cpu)?);
        Ok(())
    }

    /// Reads back what [`Adam::export`] wrote for the parameters `vars`; a missing entry names
    /// the checkpoint file.
    pub fn import(
        all: &std::collections::HashMap<String, Tensor>,
        path: &std::path::Path,
        prefix: &str,
        vars: &BTreeMap<String, Var>,
        lr: f64,
    ) -> anyhow::Result<Adam> {
        let mut a = Adam::new(lr, vars)?;
        let get = |n: String| {
            all.get(&n).cloned().ok_or_else(|| InputError::new(path, format!("checkpoint lacks optimiser state `{n}`")))
        };
        for (k, (m, s)) in a.moments.iter_mut() {
            *m = get(format!("{prefix}.exp_avg.{k}"))?;
            *s = get(format!("{prefix}.exp_avg_sq.{k}"))?;
        }
        a.step = get(format!("{prefix}.step"))?.to_dtype(DType::I64)?.to_vec1::<i64>()?[0] as u64;
        Ok(a)
    }
}
