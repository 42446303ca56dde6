//! Fixed-size policy networks: the MLP forward pass, observation normalisation and action
//! decoding (work in progress).
