//! The commands of `aro`, a function each: it loads through the driver, prints the results
//! in words or as the driver's JSON documents, writes the files and draws the progress, and
//! ends with the exit the driver's policy gives.

pub mod bench;
pub mod check;
pub mod explain;
pub mod interrupt;
pub mod output;
pub mod run;
pub mod simulate;
pub mod solve;
pub mod study;
