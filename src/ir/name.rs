//! Interned names. A [`Name`] is a `Copy` handle on one shared copy of its text: two names are
//! equal when their text is, and comparing them compares two pointers. Every name is interned
//! once per process and kept for its life (as a compiler's symbols are), so that ids carrying
//! their item's name stay `Copy` and never allocate; names are read only to display or
//! serialise them.

use serde::Serialize;
use std::collections::HashSet;
use std::sync::{Mutex, OnceLock};

/// An interned name (see the module).
#[derive(Clone, Copy)]
pub struct Name(&'static str);

impl Name {
    /// The name of `text`, interned.
    pub fn new(text: &str) -> Name {
        static NAMES: OnceLock<Mutex<HashSet<&'static str>>> = OnceLock::new();
        // A poisoned lock still holds a valid set: a panic cannot leave it half-changed.
        let mut names = NAMES
            .get_or_init(Default::default)
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        if let Some(&s) = names.get(text) {
            return Name(s);
        }
        let s: &'static str = Box::leak(text.to_owned().into_boxed_str());
        names.insert(s);
        Name(s)
    }

    pub fn as_str(self) -> &'static str {
        self.0
    }
}

impl PartialEq for Name {
    fn eq(&self, other: &Name) -> bool {
        // Interned: equal text is the same copy.
        std::ptr::eq(self.0, other.0)
    }
}

impl Eq for Name {}

impl std::hash::Hash for Name {
    fn hash<H: std::hash::Hasher>(&self, h: &mut H) {
        self.0.hash(h)
    }
}

impl PartialOrd for Name {
    fn partial_cmp(&self, other: &Name) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

/// By text, so that an order of names never depends on when they were interned.
impl Ord for Name {
    fn cmp(&self, other: &Name) -> std::cmp::Ordering {
        self.0.cmp(other.0)
    }
}

impl PartialEq<str> for Name {
    fn eq(&self, other: &str) -> bool {
        self.0 == other
    }
}

impl PartialEq<&str> for Name {
    fn eq(&self, other: &&str) -> bool {
        self.0 == *other
    }
}

impl PartialEq<String> for Name {
    fn eq(&self, other: &String) -> bool {
        self.0 == other
    }
}

impl PartialEq<Name> for String {
    fn eq(&self, other: &Name) -> bool {
        self == other.0
    }
}

impl PartialEq<Name> for str {
    fn eq(&self, other: &Name) -> bool {
        self == other.0
    }
}

impl From<Name> for String {
    fn from(n: Name) -> String {
        n.0.to_string()
    }
}

impl std::ops::Deref for Name {
    type Target = str;
    fn deref(&self) -> &str {
        self.0
    }
}

impl AsRef<str> for Name {
    fn as_ref(&self) -> &str {
        self.0
    }
}

impl std::borrow::Borrow<str> for Name {
    fn borrow(&self) -> &str {
        self.0
    }
}

impl std::fmt::Display for Name {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.0)
    }
}

impl std::fmt::Debug for Name {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:?}", self.0)
    }
}

impl Serialize for Name {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::Name;

    #[test]
    fn equal_texts_are_one_name() {
        let a = Name::new("reactor");
        let b = Name::new(&String::from("reactor"));
        assert_eq!(a, b);
        assert!(std::ptr::eq(a.as_str(), b.as_str()));
        assert_ne!(a, Name::new("reactor2"));
        assert_eq!(a, "reactor");
        assert!(Name::new("a") < Name::new("b") && Name::new("b") > Name::new("a"));
        assert_eq!(Name::new(""), Name::new(""));
    }
}
