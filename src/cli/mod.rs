//! The commands of `aro` and their printing: each command loads through the driver, prints
//! its results in words or as the driver's JSON documents, writes its files and chooses its
//! exit code.

pub mod bench;
pub mod check;
pub mod output;
pub mod run;
pub mod solve;
