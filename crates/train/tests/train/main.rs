//! m2v-train's tests, one binary (each links libtorch): the losses, networks, biLSTM and
//! pose parts against PyTorch (`golden`, `golden_sequence`; fixtures in `tests/golden/`
//! with the scripts that wrote them), k-NN against scikit-learn (`knn`), and training on
//! a tiny generated set (`training`).

mod golden;
mod golden_sequence;
mod knn;
mod training;
