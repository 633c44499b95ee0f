//! The trainable classifier in candle: an LSTM stack, the last hidden state, a dense layer.
//!
//! Parameters are kept as candle `Var`s in exactly the PyTorch layout the inference crate
//! reads (`weight_ih` `[4H, I]`, `weight_hh` `[4H, H]`, two biases `[4H]`, gate order
//! i, f, g, o; `fc.weight` `[C, H]`), so export is a copy, not a conversion. The cell is
//! written out here rather than taken from `candle_nn::rnn::LSTM` so that the input projection
//! of all time steps is one matrix product per layer instead of one per step, and so several
//! layers can be stacked under PyTorch's names; `tests/parity.rs` checks it against both
//! `candle_nn`'s cell and the inference engine.

use candle_core::{DType, Device, Tensor, Var};
use candle_nn::ops::sigmoid;
use rotorfdi_lstm::{GATES, LayerWeights, ModelWeights};

use crate::TrainError;
use crate::seeds::{self, tag};

/// One LSTM layer's trainable parameters.
#[derive(Debug)]
struct LayerParams {
    hidden_size: usize,
    w_ih: Var,
    w_hh: Var,
    b_ih: Var,
    b_hh: Var,
}

/// LSTM stack + dense layer, trained with candle on the CPU.
#[derive(Debug)]
pub struct LstmClassifier {
    device: Device,
    input_size: usize,
    layers: Vec<LayerParams>,
    num_classes: usize,
    fc_w: Var,
    fc_b: Var,
}

fn var(values: &[f32], shape: &[usize], device: &Device) -> Result<Var, TrainError> {
    let tensor = Tensor::from_slice(values, shape, device)?;
    Ok(Var::from_tensor(&tensor)?)
}

fn values(var: &Var) -> Result<Vec<f32>, TrainError> {
    Ok(var.as_tensor().flatten_all()?.to_vec1::<f32>()?)
}

impl LstmClassifier {
    /// A fresh model with PyTorch's default initialisation scale (uniform `±1/sqrt(H)`),
    /// drawn deterministically from `seed`.
    pub fn new(
        input_size: usize,
        hidden: &[usize],
        num_classes: usize,
        seed: u64,
    ) -> Result<Self, TrainError> {
        let init_seed = seeds::derive(seed, &[tag::INIT]);
        Self::from_weights(&ModelWeights::random(
            input_size,
            hidden,
            num_classes,
            init_seed,
        ))
    }

    /// A model holding a copy of `weights`.
    pub fn from_weights(weights: &ModelWeights) -> Result<Self, TrainError> {
        weights.validate()?;
        let device = Device::Cpu;
        let mut layers = Vec::with_capacity(weights.layers.len());
        for layer in &weights.layers {
            let (i, h) = (layer.input_size, layer.hidden_size);
            layers.push(LayerParams {
                hidden_size: h,
                w_ih: var(&layer.w_ih, &[GATES * h, i], &device)?,
                w_hh: var(&layer.w_hh, &[GATES * h, h], &device)?,
                b_ih: var(&layer.b_ih, &[GATES * h], &device)?,
                b_hh: var(&layer.b_hh, &[GATES * h], &device)?,
            });
        }
        let last = weights.last_hidden_size();
        Ok(Self {
            input_size: weights.input_size(),
            num_classes: weights.num_classes,
            fc_w: var(&weights.fc_w, &[weights.num_classes, last], &device)?,
            fc_b: var(&weights.fc_b, &[weights.num_classes], &device)?,
            layers,
            device,
        })
    }

    /// The device tensors must live on (the CPU).
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// Features per time step.
    pub fn input_size(&self) -> usize {
        self.input_size
    }

    /// Output classes.
    pub fn num_classes(&self) -> usize {
        self.num_classes
    }

    /// Hidden width of each layer.
    pub fn hidden_sizes(&self) -> Vec<usize> {
        self.layers.iter().map(|l| l.hidden_size).collect()
    }

    /// Every trainable parameter, for the optimizer.
    pub fn vars(&self) -> Vec<Var> {
        let mut vars = Vec::with_capacity(4 * self.layers.len() + 2);
        for layer in &self.layers {
            vars.extend([&layer.w_ih, &layer.w_hh, &layer.b_ih, &layer.b_hh].map(Var::clone));
        }
        vars.extend([self.fc_w.clone(), self.fc_b.clone()]);
        vars
    }

    /// Logits `[B, C]` for a batch `[B, T, I]` of normalized windows, recorded for backprop.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor, TrainError> {
        Ok(self.run(x, false)?)
    }

    /// Logits without recording the graph: for evaluation, where keeping every intermediate
    /// of a long window alive for a backward pass that never comes would waste memory.
    pub fn forward_detached(&self, x: &Tensor) -> Result<Tensor, TrainError> {
        Ok(self.run(x, true)?)
    }

    fn run(&self, x: &Tensor, detach: bool) -> candle_core::Result<Tensor> {
        let param = |v: &Var| {
            if detach {
                v.as_tensor().detach()
            } else {
                v.as_tensor().clone()
            }
        };
        let (batch, steps, _) = x.dims3()?;
        // Each layer's input as one `[B, I]` tensor per step. Slicing the *untracked* input
        // once per step is free in the backward pass; slicing a tracked `[B, T, 4H]`
        // projection per step would make every step's gradient a full-size padded tensor,
        // quadratic in the window length.
        let mut inputs: Vec<Tensor> = (0..steps)
            .map(|step| x.narrow(1, step, 1)?.squeeze(1))
            .collect::<candle_core::Result<_>>()?;
        for layer in &self.layers {
            let hidden = layer.hidden_size;
            let bias = (param(&layer.b_ih) + param(&layer.b_hh))?;
            // One product per step: [x_t, h] times [w_ih, w_hh]^T.
            let weights_t = Tensor::cat(&[param(&layer.w_ih), param(&layer.w_hh)], 1)?
                .t()?
                .contiguous()?;
            let mut h = Tensor::zeros((batch, hidden), DType::F32, &self.device)?;
            let mut c = h.clone();
            let mut outputs = Vec::with_capacity(steps);
            for x_t in &inputs {
                let gates = Tensor::cat(&[x_t, &h], 1)?
                    .matmul(&weights_t)?
                    .broadcast_add(&bias)?;
                // PyTorch gate order along 4H: input, forget, cell candidate, output.
                let input_gate = sigmoid(&gates.narrow(1, 0, hidden)?)?;
                let forget_gate = sigmoid(&gates.narrow(1, hidden, hidden)?)?;
                let candidate = gates.narrow(1, 2 * hidden, hidden)?.tanh()?;
                let output_gate = sigmoid(&gates.narrow(1, 3 * hidden, hidden)?)?;
                c = ((forget_gate * &c)? + (input_gate * candidate)?)?;
                h = (output_gate * c.tanh()?)?;
                outputs.push(h.clone());
            }
            inputs = outputs;
        }
        // from_weights validated at least one layer and one step is required by dims3 callers;
        // this only guards the invariant.
        let h = inputs
            .pop()
            .ok_or_else(|| candle_core::Error::Msg("empty window or no LSTM layers".into()))?;
        h.matmul(&param(&self.fc_w).t()?)?
            .broadcast_add(&param(&self.fc_b))
    }

    /// Copies the parameters out in the inference crate's layout.
    pub fn to_weights(&self) -> Result<ModelWeights, TrainError> {
        let mut layers = Vec::with_capacity(self.layers.len());
        let mut input_size = self.input_size;
        for layer in &self.layers {
            layers.push(LayerWeights {
                input_size,
                hidden_size: layer.hidden_size,
                w_ih: values(&layer.w_ih)?,
                w_hh: values(&layer.w_hh)?,
                b_ih: values(&layer.b_ih)?,
                b_hh: values(&layer.b_hh)?,
            });
            input_size = layer.hidden_size;
        }
        let weights = ModelWeights {
            layers,
            num_classes: self.num_classes,
            fc_w: values(&self.fc_w)?,
            fc_b: values(&self.fc_b)?,
        };
        weights.validate()?;
        Ok(weights)
    }

    /// Overwrites the parameters with `weights` (same architecture), e.g. to restore the best
    /// epoch after early stopping.
    pub fn load_weights(&self, weights: &ModelWeights) -> Result<(), TrainError> {
        weights.validate()?;
        if weights.input_size() != self.input_size
            || weights.num_classes != self.num_classes
            || weights.hidden_sizes() != self.hidden_sizes()
        {
            return Err(TrainError::Config(format!(
                "weights for {} -> {:?} -> {} do not fit a model {} -> {:?} -> {}",
                weights.input_size(),
                weights.hidden_sizes(),
                weights.num_classes,
                self.input_size,
                self.hidden_sizes(),
                self.num_classes
            )));
        }
        let set = |var: &Var, values: &[f32]| -> Result<(), TrainError> {
            let tensor = Tensor::from_slice(values, var.shape(), &self.device)?;
            Ok(var.set(&tensor)?)
        };
        for (params, layer) in self.layers.iter().zip(&weights.layers) {
            set(&params.w_ih, &layer.w_ih)?;
            set(&params.w_hh, &layer.w_hh)?;
            set(&params.b_ih, &layer.b_ih)?;
            set(&params.b_hh, &layer.b_hh)?;
        }
        set(&self.fc_w, &weights.fc_w)?;
        set(&self.fc_b, &weights.fc_b)
    }
}
