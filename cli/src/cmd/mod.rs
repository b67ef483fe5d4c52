//! One module per subcommand.

pub mod baselines;
pub mod detect;
pub mod evaluate;
pub mod frontend;
pub mod ground;
pub mod label;
pub mod realism;
pub mod simulate;
