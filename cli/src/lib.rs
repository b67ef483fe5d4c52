//! The library behind the `radar-ogm` command: one module per subcommand ([`cmd`]), and the
//! comparison driver ([`compare`], with its pictures in [`plot`]) that both `radar-ogm compare`
//! and `examples/compare.rs` call — the README's main job.

// The commands return typed errors instead of panicking on input (issue 16).
#![cfg_attr(not(test), warn(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing))]

pub mod cmd;
pub mod compare;
pub mod output;
pub mod plot;
pub mod scene;
