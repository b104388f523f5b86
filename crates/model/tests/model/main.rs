//! m2v-model's tests, one binary: libtorch links and trains (`tch_smoke`), every
//! numeric field of a configuration and of `model.toml` at absurd values (`absurd_fields`),
//! and the forward segmenter's stream (`streaming`).

mod absurd_fields;
mod streaming;
mod tch_smoke;
