//! aro: a declarative modelling language for robust explicit MPC and process flowsheets.

pub mod suggest;
pub mod syntax;
pub mod units;
