//! The checked model: every name resolved, every shape and unit checked, every value in SI.
//! The backends consume this and never the AST.
//!
//! **Invariant:** numbers here are SI (kg, m, s, K, mol, Pa, J, W, USD); absolute temperatures
//! are kelvin.
//!
//! The items live by family in submodules (`systems`, `problem`, `simulation`, `flowsheet`,
//! `study`), all re-exported here; this file holds the ids, the model and its dump.

pub mod eval;
mod flowsheet;
mod name;
mod problem;
mod simulation;
mod study;
mod systems;

pub use eval::{EvalError, Func};
pub use flowsheet::*;
pub use name::Name;
pub use problem::*;
pub use simulation::*;
pub use study::*;
pub use systems::*;

use crate::units::Dim;
use serde::Serialize;

/// A reference to an item: its index in the list that owns it (the model's list of its kind,
/// or for streams and blocks their flowsheet's) and its interned name, for messages. `Copy`:
/// copying or comparing an id never allocates or compares text. Serialised as the name.
/// **Invariant:** the checker creates an id only for an item it has pushed, and items are
/// never removed, so an id of a checked model always indexes its list.
pub struct Id<T> {
    pub index: usize,
    pub name: Name,
    kind: std::marker::PhantomData<fn() -> T>,
}

impl<T> Id<T> {
    /// Ids are made by the checker (and [`Model::find`]), so that every id of a checked model
    /// indexes its list.
    pub(crate) fn new(index: usize, name: impl AsRef<str>) -> Id<T> {
        Id {
            index,
            name: Name::new(name.as_ref()),
            kind: std::marker::PhantomData,
        }
    }
}

impl<T> Clone for Id<T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T> Copy for Id<T> {}

impl<T> std::fmt::Debug for Id<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}#{}", self.name, self.index)
    }
}

impl<T> PartialEq for Id<T> {
    fn eq(&self, other: &Self) -> bool {
        self.index == other.index && self.name == other.name
    }
}

impl<T> Eq for Id<T> {}

impl<T> std::hash::Hash for Id<T> {
    fn hash<H: std::hash::Hasher>(&self, h: &mut H) {
        self.index.hash(h)
    }
}

impl<T> std::fmt::Display for Id<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.name)
    }
}

impl<T> Serialize for Id<T> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.name)
    }
}

/// An item of the model by its id (the ids of a checked model always index their list).
impl<T: Item> std::ops::Index<Id<T>> for Model {
    type Output = T;
    fn index(&self, id: Id<T>) -> &T {
        &T::list(self)[id.index]
    }
}

/// Items a model holds in a list of their kind, reachable by indexing the model with their ids.
pub trait Item: Sized {
    fn list(m: &Model) -> &[Self];
    fn item_name(&self) -> &str;
}

macro_rules! items {
    ($($t:ty => $field:ident),* $(,)?) => {
        $(impl Item for $t {
            fn list(m: &Model) -> &[Self] {
                &m.$field
            }
            fn item_name(&self) -> &str {
                &self.name
            }
        })*
    };
}

items!(
    System => systems,
    UncertaintySet => uncertainty_sets,
    Controller => controllers,
    Problem => problems,
    Plant => plants,
    Scenario => scenarios,
    Simulation => simulations,
    Component => components,
    UnitOp => units,
    Flowsheet => flowsheets,
    Study => studies,
);

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Constant {
    pub name: String,
    pub value: Matrix,
    pub unit: String,
    /// An absolute temperature (kelvin), as opposed to a temperature difference.
    pub absolute: bool,
    /// Declared with `param`: flowsheets and studies refer to it by name, so that a study can
    /// change it.
    pub param: bool,
    #[serde(skip)]
    pub dim: Dim,
}

/// Everything a set of files declares, in declaration order.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Model {
    pub constants: Vec<Constant>,
    pub systems: Vec<System>,
    pub uncertainty_sets: Vec<UncertaintySet>,
    pub controllers: Vec<Controller>,
    pub problems: Vec<Problem>,
    pub plants: Vec<Plant>,
    pub scenarios: Vec<Scenario>,
    pub simulations: Vec<Simulation>,
    pub components: Vec<Component>,
    pub units: Vec<UnitOp>,
    pub flowsheets: Vec<Flowsheet>,
    pub studies: Vec<Study>,
}

impl Model {
    /// The id of the item of kind `T` named `name`, if the model holds one.
    pub fn find<T: Item>(&self, name: &str) -> Option<Id<T>> {
        T::list(self)
            .iter()
            .position(|x| x.item_name() == name)
            .map(|i| Id::new(i, name))
    }
}

/// The canonical text form of a model: indented JSON with arrays of scalars on one line,
/// deterministic for a given input.
pub fn dump(m: &Model) -> Result<String, serde_json::Error> {
    let v = serde_json::to_value(m)?;
    let mut out = String::new();
    write_json(&v, 0, &mut out);
    Ok(out)
}

fn write_json(v: &serde_json::Value, indent: usize, out: &mut String) {
    use serde_json::Value as V;
    let pad = |n: usize| "  ".repeat(n);
    match v {
        V::Array(a) if a.iter().all(|x| !x.is_array() && !x.is_object()) => {
            let parts: Vec<String> = a.iter().map(|x| x.to_string()).collect();
            out.push('[');
            out.push_str(&parts.join(", "));
            out.push(']');
        }
        V::Array(a) => {
            out.push_str("[\n");
            for (i, x) in a.iter().enumerate() {
                out.push_str(&pad(indent + 1));
                write_json(x, indent + 1, out);
                out.push_str(if i + 1 < a.len() { ",\n" } else { "\n" });
            }
            out.push_str(&pad(indent));
            out.push(']');
        }
        V::Object(o) if o.is_empty() => out.push_str("{}"),
        V::Object(o) => {
            out.push_str("{\n");
            for (i, (k, x)) in o.iter().enumerate() {
                out.push_str(&pad(indent + 1));
                out.push_str(&serde_json::Value::String(k.clone()).to_string());
                out.push_str(": ");
                write_json(x, indent + 1, out);
                out.push_str(if i + 1 < o.len() { ",\n" } else { "\n" });
            }
            out.push_str(&pad(indent));
            out.push('}');
        }
        other => out.push_str(&other.to_string()),
    }
}
