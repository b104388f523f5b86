//! m2v-model's tests, one binary: libtorch links and trains (`tch_smoke`), and every
//! numeric field of a configuration and of `model.toml` at absurd values (`absurd_fields`).

mod absurd_fields;
mod tch_smoke;
