//! The library behind the `radar-ogm` command: one module per subcommand ([`cmd`]), and the
//! comparison driver ([`compare`], with its pictures in [`plot`]) that both `radar-ogm compare`
//! and `examples/compare.rs` call — the README's main job.

pub mod cmd;
pub mod compare;
pub mod plot;
pub mod scene;
