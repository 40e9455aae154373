//! Syntax: the AST and the parser behind one [`parse`] boundary. Nothing else imports pest.

pub mod ast;
mod parser;
mod words;

pub use parser::{parse, SyntaxError, SyntaxErrorKind, MAX_CHAIN, MAX_NESTING};
