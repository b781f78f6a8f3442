//! The ORION policy and critic networks (candle, CPU inference) and their checkpoint I/O.

mod attention;
mod compress;
mod decoder;
mod encoder;
mod error;
mod gemm;
mod kernels;
mod layers;
mod policy;
mod qnet;
mod sparse;
mod weights;

pub use attention::{log_softmax, KeyMask, MultiHeadAttention, Pointer, MASK_FILL};
pub use compress::CompressedGraph;
pub use decoder::DecoderLayer;
pub use encoder::{Encoder, EncoderLayer};
pub use error::NnError;
pub use kernels::{fast_exp, full_attention, lane_max, lane_sum};
pub use layers::{FeedForward, LayerNorm, Linear};
pub use policy::{AttentionMode, PolicyNet, PolicyOutput, EMBED, ENCODER_LAYERS, FF_HIDDEN, HEADS};
pub use qnet::{QNet, QNetInput};
pub use sparse::{sparse_attention, sparse_generic, Csr};
pub use weights::{detect_format, read_state_dict, CheckpointFormat, StateDict, TensorSpec};
