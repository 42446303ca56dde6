//! # marc-export: training checkpoint → controller bundle
//!
//! Writes and inspects the bundle files the controller loads. The bundle format is defined by
//! `marc-controller`; this crate gains its writer when that format lands. Shipped bundles will
//! live in `policy-export/bundles/`.
#![deny(unsafe_code)]
#![warn(missing_docs)]
