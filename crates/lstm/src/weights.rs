//! Plain owned weights in PyTorch layout: the interchange form between training, files and the
//! fused inference representation.

use crate::error::LoadError;

/// Number of gates in an LSTM cell (input, forget, cell candidate, output).
pub const GATES: usize = 4;

/// PyTorch state-dict names of the tensors, so files interoperate with `torch.nn.LSTM`.
pub mod names {
    /// `lstm.weight_ih_l{layer}`: `[4H, I]`.
    pub fn weight_ih(layer: usize) -> String {
        format!("lstm.weight_ih_l{layer}")
    }
    /// `lstm.weight_hh_l{layer}`: `[4H, H]`.
    pub fn weight_hh(layer: usize) -> String {
        format!("lstm.weight_hh_l{layer}")
    }
    /// `lstm.bias_ih_l{layer}`: `[4H]`.
    pub fn bias_ih(layer: usize) -> String {
        format!("lstm.bias_ih_l{layer}")
    }
    /// `lstm.bias_hh_l{layer}`: `[4H]`.
    pub fn bias_hh(layer: usize) -> String {
        format!("lstm.bias_hh_l{layer}")
    }
    /// Prefix shared by every layer's input weight; its count gives the layer count.
    pub const WEIGHT_IH_PREFIX: &str = "lstm.weight_ih_l";
    /// Dense output layer weight, `[C, H_last]`.
    pub const FC_WEIGHT: &str = "fc.weight";
    /// Dense output layer bias, `[C]`.
    pub const FC_BIAS: &str = "fc.bias";
}

/// One LSTM layer's parameters, row-major, PyTorch gate order i, f, g, o along the `4H` axis.
#[derive(Debug, Clone, PartialEq)]
pub struct LayerWeights {
    /// Width of this layer's input (features for layer 0, previous hidden size otherwise).
    pub input_size: usize,
    /// Hidden (and cell) state width `H`.
    pub hidden_size: usize,
    /// `[4H, input_size]`.
    pub w_ih: Vec<f32>,
    /// `[4H, H]`.
    pub w_hh: Vec<f32>,
    /// `[4H]`.
    pub b_ih: Vec<f32>,
    /// `[4H]`.
    pub b_hh: Vec<f32>,
}

/// A whole model's parameters: an LSTM stack followed by a dense layer.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelWeights {
    /// LSTM layers, input side first.
    pub layers: Vec<LayerWeights>,
    /// Number of output classes `C`.
    pub num_classes: usize,
    /// `[C, H_last]`.
    pub fc_w: Vec<f32>,
    /// `[C]`.
    pub fc_b: Vec<f32>,
}

impl LayerWeights {
    /// Shapes of (w_ih, w_hh, b_ih, b_hh) in PyTorch layout.
    pub(crate) fn shapes(&self) -> [Vec<usize>; 4] {
        let rows = GATES * self.hidden_size;
        [
            vec![rows, self.input_size],
            vec![rows, self.hidden_size],
            vec![rows],
            vec![rows],
        ]
    }

    /// The four tensors paired with their names and shapes, in a fixed order.
    pub(crate) fn named(&self, layer: usize) -> [(String, Vec<usize>, &[f32]); 4] {
        let [s_ih, s_hh, s_bih, s_bhh] = self.shapes();
        [
            (names::weight_ih(layer), s_ih, &self.w_ih),
            (names::weight_hh(layer), s_hh, &self.w_hh),
            (names::bias_ih(layer), s_bih, &self.b_ih),
            (names::bias_hh(layer), s_bhh, &self.b_hh),
        ]
    }
}

impl ModelWeights {
    /// Deterministic random weights drawn uniformly from `±1/sqrt(H)` per layer (and
    /// `±1/sqrt(H_last)` for fc), the same scale PyTorch initialises with. Uses a small
    /// built-in generator, so the same arguments give bit-identical weights everywhere.
    pub fn random(input: usize, hidden: &[usize], classes: usize, seed: u64) -> Self {
        let mut rng = SplitMix64(seed);
        let mut layers = Vec::with_capacity(hidden.len());
        let mut input_size = input;
        for &hidden_size in hidden {
            let bound = init_bound(hidden_size);
            let rows = GATES * hidden_size;
            layers.push(LayerWeights {
                input_size,
                hidden_size,
                w_ih: rng.uniform_vec(rows * input_size, bound),
                w_hh: rng.uniform_vec(rows * hidden_size, bound),
                b_ih: rng.uniform_vec(rows, bound),
                b_hh: rng.uniform_vec(rows, bound),
            });
            input_size = hidden_size;
        }
        let bound = init_bound(input_size);
        ModelWeights {
            layers,
            num_classes: classes,
            fc_w: rng.uniform_vec(classes * input_size, bound),
            fc_b: rng.uniform_vec(classes, bound),
        }
    }

    /// Input width of the first layer (0 if there are no layers).
    pub fn input_size(&self) -> usize {
        self.layers.first().map_or(0, |layer| layer.input_size)
    }

    /// Hidden width of every layer, input side first.
    pub fn hidden_sizes(&self) -> Vec<usize> {
        self.layers.iter().map(|layer| layer.hidden_size).collect()
    }

    /// Width of the state fed to fc (0 if there are no layers).
    pub fn last_hidden_size(&self) -> usize {
        self.layers.last().map_or(0, |layer| layer.hidden_size)
    }

    /// Shape of `fc.weight`.
    pub(crate) fn fc_w_shape(&self) -> Vec<usize> {
        vec![self.num_classes, self.last_hidden_size()]
    }

    /// Checks that sizes chain from layer to layer, are non-zero, and that every flat vector
    /// holds exactly the number of values its shape implies.
    pub fn validate(&self) -> Result<(), LoadError> {
        if self.layers.is_empty() {
            return Err(LoadError::MissingTensor {
                name: names::weight_ih(0),
            });
        }
        for (k, layer) in self.layers.iter().enumerate() {
            if k > 0 {
                let previous = self.layers[k - 1].hidden_size;
                if layer.input_size != previous {
                    return Err(LoadError::Shape {
                        name: names::weight_ih(k),
                        expected: vec![GATES * layer.hidden_size, previous],
                        found: vec![GATES * layer.hidden_size, layer.input_size],
                    });
                }
            }
            for (name, shape, data) in layer.named(k) {
                check_flat(&name, &shape, data)?;
            }
        }
        check_flat(names::FC_WEIGHT, &self.fc_w_shape(), &self.fc_w)?;
        check_flat(names::FC_BIAS, &[self.num_classes], &self.fc_b)
    }
}

fn check_flat(name: &str, shape: &[usize], data: &[f32]) -> Result<(), LoadError> {
    if shape.contains(&0) {
        return Err(LoadError::ZeroSize {
            name: name.to_owned(),
            shape: shape.to_vec(),
        });
    }
    if data.len() != shape.iter().product::<usize>() {
        return Err(LoadError::WeightLength {
            name: name.to_owned(),
            expected: shape.to_vec(),
            found_len: data.len(),
        });
    }
    Ok(())
}

fn init_bound(fan: usize) -> f32 {
    if fan == 0 {
        0.0
    } else {
        1.0 / (fan as f32).sqrt()
    }
}

/// SplitMix64 (Steele, Lea & Flood 2014): tiny, fast and statistically fine for initialising
/// weights; avoids a `rand` dependency in an inference crate.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)` from the top 24 bits, exactly representable in f32.
    fn unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    fn uniform_vec(&mut self, len: usize, bound: f32) -> Vec<f32> {
        (0..len)
            .map(|_| (2.0 * self.unit() - 1.0) * bound)
            .collect()
    }
}
