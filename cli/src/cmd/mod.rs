//! One module per subcommand.

pub mod baselines;
pub mod compare;
pub mod detect;
pub mod estimate;
pub mod evaluate;
pub mod fit_prior;
pub mod frontend;
pub mod ground;
pub mod label;
pub mod prepare;
pub mod realism;
pub mod simulate;
